"""Is ``requirements.txt`` current with the dependency tables of ``pyproject.toml``?

``make lock`` writes the lock with a first line ``# pyproject-deps-sha256: <hex>``: the SHA-256 of
``[project].requires-python``, ``dependencies`` and ``optional-dependencies`` as canonical JSON.
``make test`` runs this script first; a lock made for other tables fails with one line.

Usage::

    python tools/lockcheck.py                 # exit 0 when current, 1 with one line when stale
    python tools/lockcheck.py --print-hash    # the hash ``make lock`` writes

Standard library only (``tomllib``: Python >= 3.11, the version the lock is resolved for).
"""

from __future__ import annotations

import hashlib
import json
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PREFIX = "# pyproject-deps-sha256: "


def deps_hash(pyproject: Path = ROOT / "pyproject.toml") -> str:
    """SHA-256 (hex) of the dependency tables of ``pyproject``: what the lock is resolved from."""
    project = tomllib.loads(pyproject.read_text(encoding="utf-8"))["project"]
    tables = {key: project.get(key) for key in ("requires-python", "dependencies", "optional-dependencies")}
    return hashlib.sha256(json.dumps(tables, sort_keys=True).encode()).hexdigest()


def lock_hash(lock: Path = ROOT / "requirements.txt") -> str | None:
    """The hash written on the lock's first line, or None when the lock or the line is missing."""
    if not lock.is_file():
        return None
    first = lock.read_text(encoding="utf-8").split("\n", 1)[0]
    return first[len(PREFIX) :].strip() if first.startswith(PREFIX) else None


def main(argv: list[str]) -> int:
    if "--print-hash" in argv:
        print(deps_hash())
        return 0
    if lock_hash() != deps_hash():
        print(
            "lockcheck: error: requirements.txt is stale against pyproject.toml's dependencies: run `make lock`",
            file=sys.stderr,
        )
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
