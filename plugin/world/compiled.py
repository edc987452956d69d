"""The compiled kernels of the plugin (:mod:`plugin.world.kernels`) when numba is installed.

numba is not a plugin dependency (``pip install 'namr-rrt[fast]'`` or ``[full]`` adds it). Each
kernel computes exactly what the numpy code beside its caller computes (the tests run both), so
the compiled kernels change run times, never results; without numba, or with ``NAMR_NUMBA=0`` in
the environment, the numpy code runs. :func:`kernels` imports numba and the cached machine code on
its first call in a process (~0.6 s and ~120 MB once, docs/world.md; the first compile after an
install takes a few seconds more, then it is cached on disk), not when the plugin is imported.
"""

from __future__ import annotations

import os
from types import ModuleType
from typing import Any

__all__ = ["kernels"]

_UNSET: Any = object()
_module: Any = _UNSET


def kernels() -> ModuleType | None:
    """:mod:`plugin.world.kernels`, or None when numba does not import or ``NAMR_NUMBA=0``
    (decided once per process)."""
    global _module
    if _module is _UNSET:
        _module = None
        if os.environ.get("NAMR_NUMBA", "1") != "0":
            try:
                from plugin.world import kernels as module
            except ImportError:  # numba missing (or too old for this numpy)
                return None
            _module = module
    return _module  # type: ignore[no-any-return]
