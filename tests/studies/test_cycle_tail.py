"""studies.cycle_tail: the slowest cycles compared with the rest."""

from __future__ import annotations

from studies.cycle_tail import summarise


def _row(wall: float, requested: bool, tree: int, first: bool = False) -> dict:
    return {
        "wall": wall,
        "requested": requested,
        "inferred": requested,
        "measured": False,
        "pruned": False,
        "fallback": False,
        "tree": tree,
        "subtree": 0,
        "first": first,
    }


def test_the_slow_share_shows_what_the_slow_cycles_did() -> None:
    rows = [_row(0.5, False, 10, first=True)] + [_row(0.01, False, 100) for _ in range(95)]
    rows += [_row(0.05, True, 400) for _ in range(5)]
    text = "\n".join(summarise("p", rows, 0.05))
    assert "100 cycles" in text  # the first cycle (initial iterations) is left out
    assert "| a netInfer request started | 100% | 0% |" in text
    assert "| mean tree nodes | 400 | 100 |" in text
