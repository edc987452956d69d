"""docs/planners.md's parameter tables list every planner config field with its default and range
(so the page cannot fall behind the dataclasses)."""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import pytest

from plugin.planners import config as C

DOC = Path(__file__).resolve().parents[2] / "docs" / "planners.md"

#: the line above each table -> (its class, the class whose fields it does not repeat)
TABLES = {
    "All planners (`RiskRRTConfig`)": (C.RiskRRTConfig, None),
    "Sub-tree planners: bi, multi, nmr, namr (`SubTreeConfig`)": (C.SubTreeConfig, C.RiskRRTConfig),
    "`bi_risk_rrt` only": (C.BiRiskRRTConfig, C.SubTreeConfig),
    "multi, nmr, namr (`MultiRiskRRTConfig`)": (C.MultiRiskRRTConfig, C.SubTreeConfig),
    "nmr, namr (`NeuralConfig`)": (C.NeuralConfig, C.MultiRiskRRTConfig),
    "`nmr_rrt` only": (C.NMRRRTConfig, C.NeuralConfig),
    "`namr_rrt` only": (C.NAMRRRTConfig, C.NeuralConfig),
}


def _range(f: dataclasses.Field) -> str:
    m = f.metadata
    if "choices" in m:
        return " / ".join(map(str, m["choices"]))
    if isinstance(f.default, bool):
        return "bool"
    lo, hi = m.get("range", (m.get("above", -math.inf), math.inf))
    return "[" + ", ".join("inf" if math.isinf(x) else f"{x:g}" for x in (lo, hi)) + "]"


def _default(f: dataclasses.Field) -> str:
    return str(f.default).lower() if isinstance(f.default, bool) else str(f.default)


def _own(cls: type, parent: type | None) -> dict[str, tuple[str, str]]:
    """Fields ``cls`` adds or changes over ``parent``: name -> (default, range) as the page writes them."""
    before = {f.name: f for f in dataclasses.fields(parent)} if parent else {}
    out = {}
    for f in dataclasses.fields(cls):
        p = before.get(f.name)
        if f.name != "name" and (p is None or p.default != f.default or p.metadata.get("doc") != f.metadata.get("doc")):
            out[f.name] = (_default(f), _range(f))
    return out


def _table(text: str, heading: str) -> dict[str, tuple[str, str]]:
    block = text.split(heading + "\n\n", 1)[1].split("\n\n", 1)[0]
    rows = {}
    for line in block.splitlines()[2:]:
        cells = [c.strip() for c in line.strip("|").split("|")]
        rows[re.sub(r"`", "", cells[0])] = (cells[1], cells[2])
    return rows


@pytest.mark.parametrize("heading", list(TABLES))
def test_every_field_is_documented_with_its_default_and_range(heading: str) -> None:
    cls, parent = TABLES[heading]
    assert _table(DOC.read_text(), heading) == _own(cls, parent)


@pytest.mark.parametrize("heading", list(TABLES))
def test_every_field_says_why_it_stays(heading: str) -> None:
    """Issue 22: an option stays for a measured benefit, a safety guarantee or the paper's algorithm,
    said in one line beside it."""
    block = DOC.read_text().split(heading + "\n\n", 1)[1].split("\n\n", 1)[0]
    lines = block.splitlines()
    assert lines[0].rstrip().endswith("| why it stays |")
    for line in lines[2:]:
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        assert len(cells) == 5 and len(cells[4]) > 10, line
