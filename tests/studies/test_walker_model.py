"""``studies.walker_model`` (fit) and ``studies.recorded_prediction`` (error table, timing) on small
synthetic ETH/UCY-format files (the real recordings are never read by the tests)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from plugin.world.learned import FORMAT, load_walker_model
from studies import recorded_prediction, walker_model
from tests.bench.test_recorded_crowds import write_scene


@pytest.fixture
def scenes(tmp_path: Path) -> Path:
    folder = tmp_path / "ethucy"
    folder.mkdir()
    write_scene(folder / "scene_a.txt", walkers=12, seconds=120.0, seed=1)
    write_scene(folder / "scene_b.txt", walkers=10, seconds=60.0, seed=2, sep=" ")
    return folder


def test_fit_writes_a_model_and_the_table_covers_every_model(scenes: Path, tmp_path: Path) -> None:
    out = tmp_path / "walker.npz"
    facts = tmp_path / "facts.json"
    argv = [str(scenes), "--train", "scene_a", "--variant", "ridge", "--out", str(out), "--json", str(facts)]
    assert walker_model.main(argv) == 0
    model = load_walker_model(out)
    assert model.info["format"] == FORMAT and model.info["train_scenes"] == ["scene_a"]
    assert model.neighbours == 0 and set(model.heads) == set(range(walker_model.MIN_STEPS, walker_model.PAST_STEPS + 1))
    assert json.loads(facts.read_text())["ridge"]["val_error_m"] > 0

    table = tmp_path / "rows.json"
    args = [str(scenes), "--val", "scene_a", "--heldout", "scene_b", "--weights", str(out), "--json", str(table)]
    assert recorded_prediction.main(args) == 0
    rows = json.loads(table.read_text())
    assert {(r["split"], r["model"], r["horizon_s"]) for r in rows} == {
        (s, m, h) for s in ("validation", "held-out") for m in recorded_prediction.MODELS for h in (1.0, 2.0, 4.0)
    }
    assert all(r["n"] > 0 and 0.0 <= r["median_m"] <= r["p90_m"] for r in rows)


def test_split_and_samples_keep_windows_inside(scenes: Path) -> None:
    crowd = walker_model.load_scene(scenes, "scene_a")
    cut = walker_model.split_time(crowd)
    lo, hi = crowd.time_span
    assert cut == pytest.approx(lo + 0.8 * (hi - lo))
    s = walker_model.samples(crowd, cut, hi, neighbours=2)
    n = walker_model.PAST_STEPS
    assert s.feats[n].shape[1] == 2 * n + 5 * 2 and s.targets[n].shape[1] == 2 * walker_model.HORIZON_STEPS
    # every sample of the validation split needs 3.2 s of past and 4.8 s of future after the cut
    grid = np.arange(cut, hi + 1e-9, walker_model.STEP).size
    assert s.feats[n].shape[0] <= 12 * max(grid - n - walker_model.HORIZON_STEPS, 0)
    f, t = walker_model.mirror(s.feats[n], s.targets[n], n, 2)
    assert f.shape[0] == 2 * s.feats[n].shape[0]
    np.testing.assert_allclose(f[s.feats[n].shape[0] :, 1], -s.feats[n][:, 1])


def test_timing_reports_both_predictors() -> None:
    res = recorded_prediction.timing(people=5, calls=5, walker=load_walker_model())
    assert res["learned_us"] > 0 and res["constant_velocity_us"] > 0 and res["ratio"] > 0
