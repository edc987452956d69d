"""The plugin's public API runs in a process where torch, h5py, hydra, tqdm, matplotlib, datagen, model and bench cannot load.

A meta-path finder installed before anything else raises ImportError for those packages and
records every attempt, so even an import guarded by ``try/except ImportError`` is caught.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from test_heuristic import build_test_model

from plugin.interfaces import Status

FORBIDDEN = ("torch", "h5py", "hydra", "omegaconf", "tqdm", "matplotlib", "datagen", "model", "bench")

SCRIPT = textwrap.dedent(
    """
    import importlib.abc, json, sys

    FORBIDDEN = set(json.loads(sys.argv[2]))
    attempts = []

    class Block(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if name.split(".")[0] in FORBIDDEN:
                attempts.append(name)
                raise ImportError(f"{name} is blocked in this test")
            return None

    sys.meta_path.insert(0, Block())

    import numpy as np
    import plugin
    from plugin.world.occupancy import OccupancyMap

    free = np.ones((300, 300), bool)
    free[100:200, 140:160] = False
    occ = OccupancyMap(free, resolution=0.054)
    model = plugin.OnnxRegionModel(sys.argv[1])
    a, b = occ.grid_to_world(np.array([20.0, 150.0])), occ.grid_to_world(np.array([280.0, 150.0]))
    report = {}
    with plugin.NeuralHeuristic(model, occ, max_iter=8) as heuristic:
        region = heuristic.infer(a, b)
        heuristic.request(a, b)
        assert heuristic.poll() is not None
        report["connected"] = bool(region.connected)
        report["region_points"] = int(region.region.shape[0])
        make_planner = getattr(plugin, "make_planner", None)
        if make_planner is None:
            try:
                from plugin.planners import make_planner
            except ImportError:
                make_planner = None
        if make_planner is not None:
            planner = make_planner("namr_rrt", occ, heuristic=heuristic, rng=0)
            status = planner.reset(np.array([a[0], a[1], 0.0]), b)
            steps = []
            for k in range(3):
                out = planner.step(0.1 * k, np.array([a[0], a[1], 0.0]), np.zeros((0, 3)))
                steps.append(out.status.value)
            report["planner"] = [status.value, *steps]
    from plugin.world.crowd import CrowdConfig, CrowdTracker
    tracker = CrowdTracker(CrowdConfig(model="learned"))
    for k in range(20):
        tracker.update(0.2 * k, np.array([[1, 0.2 * k, 0.0]]))
    report["learned"] = list(tracker.predict(4.0 + 0.2 * np.arange(31))[0].shape)
    report["attempts"] = attempts
    report["loaded"] = sorted(m for m in sys.modules if m.split(".")[0] in FORBIDDEN)
    print("REPORT " + json.dumps(report))
    """
)


@pytest.mark.parametrize("optional", [(), ("numba",)], ids=["numba-allowed", "without-numba"])
def test_plugin_runs_without_torch(tmp_path: Path, repo_root: Path, optional: tuple[str, ...]) -> None:
    """Also with numba blocked: the plugin's only optional import (its compiled search) falls back."""
    path = build_test_model(tmp_path / "disc.onnx")
    env = {k: v for k, v in os.environ.items() if k != "NAMR_NUMBA"}  # the plugin tries numba itself
    proc = subprocess.run(
        [sys.executable, "-c", SCRIPT, str(path), json.dumps(FORBIDDEN + optional)],
        cwd=repo_root,
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    line = next(row for row in proc.stdout.splitlines() if row.startswith("REPORT "))
    report = json.loads(line[len("REPORT ") :])
    assert {name.split(".")[0] for name in report["attempts"]} == set(optional) and report["loaded"] == []
    assert report["region_points"] > 0 and report["connected"]
    assert report["learned"] == [1, 31, 2]  # the learned crowd predictor is numpy only
    if "planner" in report:  # reset + 3 steps of namr_rrt driven by the ONNX heuristic
        assert report["planner"][0] == Status.RUNNING.value
        assert set(report["planner"][1:]) <= {s.value for s in Status}
