"""plugin.params: the options the datagen and model configs added (an exclusive upper bound, the
type of a field whose default is None, integer pairs), each refusal one line naming the field."""

from __future__ import annotations

from dataclasses import dataclass

import pytest

from plugin.params import param, validate


@dataclass(frozen=True)
class _Cfg:
    dropout: float = param(0.0, 0.0, None, "a fraction below 1", below=1.0)
    workers: int | None = param(None, 1, None, "worker count (None: all)", kind=int)
    limit: float | None = param(None, 0.0, None, "a number (None: none)")
    counts: tuple[int, int] = param((8, 12), 0, None, "an integer range")
    sides: tuple[float, float] = param((1.0, 2.0), 1, None, "a number range")

    def __post_init__(self) -> None:
        validate(self, "cfg")


def test_defaults_and_good_values_pass() -> None:
    _Cfg()
    _Cfg(dropout=0.99, workers=3, limit=2.5, counts=(0, 0), sides=(1, 2.5))


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"dropout": 1.0}, "cfg.dropout must be < 1, got 1.0"),
        ({"dropout": -0.1}, "cfg.dropout must be >= 0, got -0.1"),
        ({"workers": 2.5}, "cfg.workers must be an integer, got 2.5"),
        ({"workers": 0}, "cfg.workers must be >= 1, got 0"),
        ({"limit": "x"}, "cfg.limit must be a finite number, got 'x'"),
        ({"counts": (1.5, 3)}, "cfg.counts must be a (low, high) pair of integers with low <= high, got (1.5, 3)"),
        ({"counts": (-1, 3)}, "cfg.counts must be >= 0 at both ends, got (-1, 3)"),
        ({"sides": (3, 2)}, "cfg.sides must be a (low, high) pair of finite numbers with low <= high, got (3, 2)"),
    ],
)
def test_a_wrong_value_is_one_line_naming_the_field(values: dict[str, object], message: str) -> None:
    with pytest.raises(ValueError) as info:
        _Cfg(**values)  # type: ignore[arg-type]
    assert str(info.value) == message
