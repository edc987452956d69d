"""Fit the learned walker predictor (``plugin/world/learned.py``) to recorded ETH/UCY walkers.

    python -m studies.walker_model DATA_DIR [--train biwi_eth crowds_zara02] [--variant auto]
        [--out plugin/models/walker_model.npz] [--json OUT]

``DATA_DIR`` is a folder of ETH/UCY files (``frame id x y``; default ``$NAMR_ETHUCY_DIR``); the
training scenes are named by file stem, and their time is scaled as the benchmark does
(:data:`bench.placement.DEFAULT_TIME_SCALES`: ``biwi_eth`` by 10/6). Nothing read from the files is
written anywhere but the fitted weights.

* **Split.** Each recording's first 80 % in time is the training split, the last 20 % the
  validation split (:func:`split_time`); every choice (variant, ridge penalty, hidden size) is made
  on the validation split. The held-out scene (``students001`` in this project) must not be among
  ``--train``; it is evaluated by ``studies.recorded_prediction`` only.
* **Samples** (:func:`samples`): each track is resampled at 0.4 s steps on the recording's grid;
  an anchor is a grid time with ``L`` steps of past and 12 steps (4.8 s) of future inside the
  track; features are :func:`plugin.world.learned.walker_features` (the function the tracker
  uses), targets the future displacements in the person's frame. Mirror images (y -> -y in the
  person's frame) double the training samples.
* **Variants** (``--variant``): ``ridge`` (past displacements, ridge regression), ``neighbours``
  (plus the 4 nearest neighbours' features, ridge) and ``mlp`` (``neighbours`` plus a 32-unit
  tanh layer fitted to the ridge's residual with Adam). ``auto`` fits all three and keeps the one
  with the lowest mean validation error over the 12 horizons.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bench.placement import DEFAULT_TIME_SCALES, recorded_data_dir
from bench.recorded import SECONDS_PER_FRAME, TrajectoryCrowd, load_eth_ucy
from plugin.world.learned import (
    FORMAT,
    NEIGHBOUR_FEATURES,
    SHIPPED_WEIGHTS,
    load_walker_model,
    person_frames,
    walker_features,
)

STEP = 0.4
PAST_STEPS = 8
MIN_STEPS = 2
HORIZON_STEPS = 12
NEIGHBOURS = 4
NEIGHBOUR_RANGE = 6.0
#: share of each recording (in time) used for training; the rest is the validation split
TRAIN_SHARE = 0.8
TRAIN_SCENES = ("biwi_eth", "crowds_zara02")
LAMBDAS = (0.01, 0.1, 1.0, 10.0, 100.0, 1000.0)
VARIANTS = ("ridge", "neighbours", "mlp")


def load_scene(folder: Path, stem: str) -> TrajectoryCrowd:
    """One recording of ``folder`` with the benchmark's time scale for its stem."""
    scale = DEFAULT_TIME_SCALES.get(stem, 1.0)
    return load_eth_ucy(folder / f"{stem}.txt", seconds_per_frame=SECONDS_PER_FRAME * scale)


def split_time(crowd: TrajectoryCrowd, share: float = TRAIN_SHARE) -> float:
    """Seconds on the recording's clock where its training split ends and validation begins."""
    lo, hi = crowd.time_span
    return lo + share * (hi - lo)


@dataclass
class Samples:
    """Per past length ``L``: features ``(N, F_L)`` and targets ``(N, 2H)`` (person frame, m)."""

    feats: dict[int, np.ndarray]
    targets: dict[int, np.ndarray]


def samples(crowd: TrajectoryCrowd, t_lo: float, t_hi: float, neighbours: int) -> Samples:
    """Training or validation samples whose whole window (past and future) lies in ``[t_lo, t_hi]``."""
    grid = np.arange(t_lo, t_hi + 1e-9, STEP)
    xy, present = crowd.positions_at(grid)  # (M, G, 2), (M, G)
    feats: dict[int, list[np.ndarray]] = {n: [] for n in range(MIN_STEPS, PAST_STEPS + 1)}
    targets: dict[int, list[np.ndarray]] = {n: [] for n in feats}
    m, g_count = present.shape
    # steps of past available at each grid point: run length of presence ending there
    run = np.zeros((m, g_count), dtype=np.int64)
    for g in range(g_count):
        run[:, g] = np.where(present[:, g], (run[:, g - 1] + 1) if g else 1, 0)
    ahead_ok = np.zeros((m, g_count), dtype=bool)
    for g in range(g_count - HORIZON_STEPS):
        ahead_ok[:, g] = present[:, g : g + HORIZON_STEPS + 1].all(axis=1)
    for g in range(1, g_count - HORIZON_STEPS):
        here = present[:, g]
        others = np.flatnonzero(here)
        o_xy = xy[others, g]
        o_v = np.where(present[others, g - 1][:, None], (xy[others, g] - xy[others, g - 1]) / STEP, 0.0)
        slot = np.full(m, -1)
        slot[others] = np.arange(others.size)
        for n in range(MIN_STEPS, PAST_STEPS + 1):
            who = np.flatnonzero(ahead_ok[:, g] & (run[:, g] > n))
            if who.size == 0:
                continue
            past = xy[who, g - n : g + 1]  # (N, n + 1, 2)
            frames = person_frames(past)
            f = walker_features(past, frames, o_xy, o_v, slot[who], neighbours, NEIGHBOUR_RANGE, STEP)
            fut = xy[who, g + 1 : g + HORIZON_STEPS + 1] - xy[who, g][:, None, :]
            local = np.einsum("nij,nhj->nhi", frames, fut).reshape(who.size, -1)
            feats[n].append(f)
            targets[n].append(local)
    return Samples(
        {
            n: np.concatenate(v) if v else np.zeros((0, 2 * n + NEIGHBOUR_FEATURES * neighbours))
            for n, v in feats.items()
        },
        {n: np.concatenate(v) if v else np.zeros((0, 2 * HORIZON_STEPS)) for n, v in targets.items()},
    )


def merge(parts: list[Samples]) -> Samples:
    """One sample set from several recordings."""
    keys = parts[0].feats.keys()
    return Samples(
        {n: np.concatenate([p.feats[n] for p in parts]) for n in keys},
        {n: np.concatenate([p.targets[n] for p in parts]) for n in keys},
    )


def mirror(feats: np.ndarray, targets: np.ndarray, steps: int, neighbours: int) -> tuple[np.ndarray, np.ndarray]:
    """The samples and their mirror images (y -> -y in the person's frame)."""
    sf = np.ones(feats.shape[1])
    sf[1 : 2 * steps : 2] = -1.0
    for k in range(neighbours):
        base = 2 * steps + NEIGHBOUR_FEATURES * k
        sf[base + 1] = sf[base + 3] = -1.0
    st = np.ones(targets.shape[1])
    st[1::2] = -1.0
    return np.concatenate([feats, feats * sf]), np.concatenate([targets, targets * st])


def fit_ridge(x: np.ndarray, y: np.ndarray, lam: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(mu, sd, linear (F + 1, 2H))``: ridge on standardised features, the bias unpenalised."""
    mu = x.mean(axis=0)
    sd = x.std(axis=0)
    sd = np.where(sd > 1e-9, sd, 1.0)
    z = np.concatenate([(x - mu) / sd, np.ones((x.shape[0], 1))], axis=1)
    pen = lam * np.eye(z.shape[1])
    pen[-1, -1] = 0.0
    w = np.linalg.solve(z.T @ z + pen, z.T @ y)
    return mu, sd, w


def fit_hidden(
    z: np.ndarray, r: np.ndarray, units: int, seed: int, epochs: int = 300, lr: float = 3e-3, decay: float = 1e-4
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A tanh layer ``tanh(z W1 + b1) W2 + b2`` fitted to residuals ``r`` by Adam (minibatch 256, MSE)."""
    rng = np.random.default_rng(seed)
    f = z.shape[1]
    params = [
        rng.normal(0.0, 1.0 / math.sqrt(f), (f, units)),
        np.zeros(units),
        np.zeros((units, r.shape[1])),
        np.zeros(r.shape[1]),
    ]
    m1 = [np.zeros_like(p) for p in params]
    m2 = [np.zeros_like(p) for p in params]
    t = 0
    for _ in range(epochs):
        order = rng.permutation(z.shape[0])
        for s in range(0, z.shape[0], 256):
            idx = order[s : s + 256]
            xb, yb = z[idx], r[idx]
            h = np.tanh(xb @ params[0] + params[1])
            err = (h @ params[2] + params[3] - yb) / idx.size
            g2, gb2 = h.T @ err + decay * params[2], err.sum(axis=0)
            dh = (err @ params[2].T) * (1.0 - h**2)
            g1, gb1 = xb.T @ dh + decay * params[0], dh.sum(axis=0)
            t += 1
            for p, g, a, b in zip(params, (g1, gb1, g2, gb2), m1, m2):
                a *= 0.9
                a += 0.1 * g
                b *= 0.999
                b += 0.001 * g * g
                p -= lr * (a / (1 - 0.9**t)) / (np.sqrt(b / (1 - 0.999**t)) + 1e-8)
    return params[0], params[1], params[2], params[3]


def mean_error(pred: np.ndarray, target: np.ndarray) -> float:
    """Mean Euclidean error over samples and horizons, m."""
    d = (pred - target).reshape(pred.shape[0], -1, 2)
    return float(np.hypot(d[..., 0], d[..., 1]).mean())


def fit_variant(
    train: Samples, val: Samples, variant: str, seed: int = 0
) -> tuple[dict[str, np.ndarray], dict[str, object]]:
    """Arrays of a weights file (without ``info``) and the validation facts of one variant."""
    k = 0 if variant == "ridge" else NEIGHBOURS
    arrays: dict[str, np.ndarray] = {}
    facts: dict[str, object] = {"variant": variant, "per_steps": {}}
    total_err, total_n = 0.0, 0
    for n in range(MIN_STEPS, PAST_STEPS + 1):
        f = 2 * n + NEIGHBOUR_FEATURES * k
        xt, yt = mirror(train.feats[n][:, :f], train.targets[n], n, k)
        xv, yv = val.feats[n][:, :f], val.targets[n]
        best: tuple[float, float, tuple[np.ndarray, np.ndarray, np.ndarray]] | None = None
        for lam in LAMBDAS:
            mu, sd, w = fit_ridge(xt, yt, lam)
            err = mean_error(((xv - mu) / sd) @ w[:-1] + w[-1], yv)
            if best is None or err < best[0]:
                best = (err, lam, (mu, sd, w))
        assert best is not None
        err, lam, (mu, sd, w) = best
        arrays[f"mu_{n}"], arrays[f"sd_{n}"], arrays[f"linear_{n}"] = mu, sd, w
        entry: dict[str, object] = {"train": int(xt.shape[0]), "val": int(xv.shape[0]), "lambda": lam}
        if variant == "mlp":
            zt = (xt - mu) / sd
            zv = (xv - mu) / sd
            w1, b1, w2, b2 = fit_hidden(zt, yt - (zt @ w[:-1] + w[-1]), 32, seed + n)
            err_h = mean_error(zv @ w[:-1] + w[-1] + np.tanh(zv @ w1 + b1) @ w2 + b2, yv)
            entry["ridge_val_error_m"] = round(err, 4)
            err = err_h
            arrays[f"w1_{n}"], arrays[f"b1_{n}"], arrays[f"w2_{n}"], arrays[f"b2_{n}"] = w1, b1, w2, b2
        entry["val_error_m"] = round(err, 4)
        facts["per_steps"][n] = entry  # type: ignore[index]
        total_err += err * xv.shape[0]
        total_n += xv.shape[0]
    facts["val_error_m"] = round(total_err / max(total_n, 1), 4)
    facts["neighbours"] = k
    return arrays, facts


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("data_dir", nargs="?", default=None, help="folder of ETH/UCY files (default $NAMR_ETHUCY_DIR)")
    parser.add_argument("--train", nargs="+", default=list(TRAIN_SCENES), help="training scenes (file stems)")
    parser.add_argument("--variant", default="auto", choices=("auto", *VARIANTS))
    parser.add_argument("--out", default=str(SHIPPED_WEIGHTS))
    parser.add_argument("--json", help="write the validation facts of every variant here")
    args = parser.parse_args(argv)
    folder = recorded_data_dir(args.data_dir, what="studies.walker_model", key="DATA_DIR")
    train_parts, val_parts = [], []
    for stem in args.train:
        crowd = load_scene(folder, stem)
        cut = split_time(crowd)
        lo, hi = crowd.time_span
        train_parts.append(samples(crowd, lo, cut, NEIGHBOURS))
        val_parts.append(samples(crowd, cut, hi, NEIGHBOURS))
    train, val = merge(train_parts), merge(val_parts)
    variants = VARIANTS if args.variant == "auto" else (args.variant,)
    results = {}
    for variant in variants:
        arrays, facts = fit_variant(train, val, variant)
        results[variant] = (arrays, facts)
        print(f"{variant}: validation mean error over 0.4-4.8 s {facts['val_error_m']:.4f} m")
    chosen = min(results, key=lambda v: float(results[v][1]["val_error_m"]))  # type: ignore[arg-type]
    arrays, facts = results[chosen]
    info = {
        "format": FORMAT,
        "step": STEP,
        "past_steps": PAST_STEPS,
        "min_steps": MIN_STEPS,
        "neighbours": int(facts["neighbours"]),  # type: ignore[call-overload]
        "neighbour_range": NEIGHBOUR_RANGE,
        "variant": chosen,
        "train_scenes": list(args.train),
        "time_scales": {s: DEFAULT_TIME_SCALES.get(s, 1.0) for s in args.train},
        "split": f"first {TRAIN_SHARE:.0%} of each recording in time (mirrored); validation the rest",
        "validation": {v: r[1] for v, r in results.items()},
        "command": "python -m studies.walker_model " + " ".join(argv if argv is not None else sys.argv[1:]),
    }
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    payload = {"info": np.array(json.dumps(info)), "horizons": STEP * np.arange(1, HORIZON_STEPS + 1), **arrays}
    np.savez_compressed(out, **payload)  # type: ignore[arg-type]
    load_walker_model(out)  # the file reads back
    print(f"kept {chosen}; wrote {out} ({out.stat().st_size / 1024:.1f} KiB)")
    if args.json:
        Path(args.json).write_text(json.dumps({v: r[1] for v, r in results.items()}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
