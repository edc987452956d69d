"""results.jsonl on resume: a record is judged by parsing it, never by its newline; bad bytes are
one line with the line number."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from bench.config import BenchSetupError
from bench.runner import load_results


def _lines(*keys: str) -> bytes:
    return b"".join(json.dumps({"key": k, "outcome": "reached"}).encode() + b"\n" for k in keys)


def test_a_complete_last_record_without_its_newline_is_kept(tmp_path: Path) -> None:
    path = tmp_path / "results.jsonl"
    path.write_bytes(_lines("a", "b").rstrip(b"\n"))
    assert [r["key"] for r in load_results(path)] == ["a", "b"]
    assert path.read_bytes() == _lines("a", "b")  # the newline is back, nothing cut
    assert [r["key"] for r in load_results(path)] == ["a", "b"]


def test_a_torn_last_record_is_cut(tmp_path: Path) -> None:
    path = tmp_path / "results.jsonl"
    path.write_bytes(_lines("a") + b'{"key": "b", "outc')
    assert [r["key"] for r in load_results(path)] == ["a"]
    assert path.read_bytes() == _lines("a")


def test_bytes_that_are_not_utf8_name_the_line(tmp_path: Path) -> None:
    path = tmp_path / "results.jsonl"
    path.write_bytes(_lines("a") + b'{"key": "\xff\xfe"}\n' + _lines("c"))
    with pytest.raises(BenchSetupError, match=r"results.jsonl:2: not UTF-8 text"):
        load_results(path)
