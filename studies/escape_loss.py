"""How the tree lost its last way off the robot's spot before a pedestrian contact.

    python -m studies.escape_loss OUT_DIR [--limit 40] [--deep 10]

Re-runs the pedestrian-contact runs of a finished benchmark (``OUT_DIR/results.jsonl`` and its
``settings.json``; the iteration budget makes the re-run identical, as in
:mod:`studies.collision_anatomy`). A *way out* is a root-tree node at least ``--deep`` levels deep
and farther than :data:`studies.collision_anatomy.AWAY_M` from the robot. Per run it finds the last
cycle whose tree (after growth) held one and tells how the next cycle lost it:

* ``not_followed``: the branch the robot took (its first move's subtree) held none; tagged with
  ``turned`` / ``dodged`` when the turn-in-place or dodge rule replaced the selected branch;
* ``reset``: the next cycle re-rooted at the measured pose (the tree restarts);
* ``pruned``: the next cycle's re-check with the new prediction removed every way out; tagged
  with the check (``risk``: ``P_collision`` / ``P_static`` over the thresholds; ``rest``: the braking
  stop of a node of depth <= ``rest_steps`` meets a predicted person) and the level of the
  shallowest failing node on most of the cut branches, and whether someone new was in view;
* ``faded``: kept through the re-check, but the branch the robot follows shortened below
  ``--deep`` levels and growth did not extend it (``end_open`` per cycle: whether the followed
  branch's end has a child or a candidate control that passes Extend's checks);
* ``never`` (no way out in the whole run) / ``held_to_contact``.

Prints one JSON line per run and a count of the verdicts.
"""

from __future__ import annotations

import argparse
import json
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from bench.episodes import EpisodeFactory
from bench.sim import CycleRecord
from studies.collision_anatomy import _job, away, deepest, load_run


def can_grow(planner: Any, node: int) -> bool:
    """Whether the tree can go on from ``node``: it has a child, or one of Extend's candidate
    controls from it passes every check."""
    return bool(planner.tree.children(node).size) or bool(planner.growth.candidates(node)[2].any())


def cut_reason(tree: Any, leaves: np.ndarray, risk: np.ndarray, rest: np.ndarray) -> str | None:
    """The most common ``<check>@<level>`` of the shallowest failing node on the branches to
    ``leaves``; None when none of them is cut."""
    cuts: Counter[str] = Counter()
    for leaf in leaves:
        for node in tree.path(int(leaf))[1:]:  # the root is never pruned
            if risk[node] or rest[node]:
                cuts[f"{'risk' if risk[node] else 'rest'}@{int(tree.depths[node])}"] += 1
                break
    return cuts.most_common(1)[0][0] if cuts else None


def escape_loss(factory: EpisodeFactory, row: dict[str, Any], deep: int) -> dict[str, Any]:
    """Re-run the contact run ``row`` and tell how its last way out was lost (module docstring)."""
    cycles: list[dict[str, Any]] = []
    pending: dict[str, Any] = {}

    def watch(planner: Any) -> None:
        recheck = planner._recheck
        seen: dict[str, np.ndarray] = {}

        def wrapped() -> int:
            tree = planner.tree
            ids = planner.crowd.ids.copy()
            pending["new_people"] = int(np.setdiff1d(ids, seen["ids"]).size) if "ids" in seen else 0
            seen["ids"] = ids
            out = away(tree)
            pending["before"] = deepest(tree, out)
            if pending["before"] >= deep - 1:
                _, _, risk, rest = planner.recheck_failures()
                pending["cut"] = cut_reason(tree, np.flatnonzero(out & (tree.depths >= deep - 1)), risk, rest)
            removed = recheck()
            pending["after"] = deepest(tree, away(tree))
            return removed

        planner._recheck = wrapped

    def hook(rec: CycleRecord) -> None:
        planner = rec.planner
        if not cycles:
            watch(planner)
        tree, info = planner.tree, rec.result.info
        chosen, end_open = -1, None
        if info.best_node is not None and info.best_node > 0:
            path = tree.path(int(info.best_node))
            chosen = deepest(tree, away(tree) & tree.subtree_mask(path[1:2]))
            end_open = can_grow(planner, int(path[-1]))
        cycles.append(
            dict(
                t=round(float(rec.now), 1),
                rerooted=info.rerooted,
                post=deepest(tree, away(tree)),
                chosen=chosen,
                end_open=end_open,
                running=rec.result.status.value == "running",
                turned=bool(info.turned),
                dodged=bool(info.dodged),
                **pending,
            )
        )
        pending.clear()

    result, _ = factory.run(_job(row), on_cycle=hook)
    out: dict[str, Any] = {"key": row["key"], "outcome": result.outcome.value}
    held = [i for i, c in enumerate(cycles) if c["post"] >= deep]
    if not held:
        return {**out, "verdict": "never"}
    k = held[-1]
    out["lost_s_before_end"] = round(cycles[-1]["t"] - cycles[k]["t"], 1)
    if k + 1 >= len(cycles):
        return {**out, "verdict": "held_to_contact"}
    c0, c1 = cycles[k], cycles[k + 1]
    if c0["chosen"] < deep:
        tags = [t for t in ("turned", "dodged") if c0[t]] + ([] if c0["running"] else ["stopped"])
        verdict = ":".join(["not_followed", *tags])
    elif c1["rerooted"] == "measured":
        verdict = "reset"
    elif c1.get("before", -1) >= deep - 1 and c1.get("after", -1) < deep - 1:
        cut = c1.get("cut") or "none@0"
        check, level = cut.split("@")
        band = "1" if level == "1" else ("2-3" if int(level) <= 3 else ">3")
        verdict = f"pruned:{check}@{band}" + (":new_person" if c1.get("new_people") else "")
    else:
        verdict = "faded"
    return {**out, "verdict": verdict, "cycles": cycles[max(k - 1, 0) : k + 3]}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out_dir")
    parser.add_argument("--limit", type=int, default=40)
    parser.add_argument("--deep", type=int, default=10, help="levels of a way out")
    args = parser.parse_args(argv)
    factory, rows = load_run(Path(args.out_dir))
    rows = [r for r in rows if r["outcome"] == "collision_pedestrian"][: args.limit]
    verdicts: Counter[str] = Counter()
    for row in rows:
        info = escape_loss(factory, row, args.deep)
        print(json.dumps(info), flush=True)
        verdicts[info["verdict"]] += 1
    print(dict(verdicts.most_common()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
