"""model.evaluate: report folder, metric definitions, coverage, connectivity via plugin.guidance.region,
.pt vs .onnx, test-only datasets, per-family figures, no Hydra folders in the working directory."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir

from datagen.families import FAMILY_NAMES
from model.data import DataError
from model.evaluate import connectivity_positions, evaluate, path_coverage
from model.train import segmentation_metrics

#: Quick netInfer settings for the 64 px tiny maps.
QUICK = ("max_iter=3", "link_radius_px=8", "progress=false")


def _cfg(conf_dir: Path, *overrides: str):
    with initialize_config_dir(str(conf_dir), version_base="1.3"):
        return compose("evaluate", overrides=list(overrides))


def _strict(text: str) -> dict:
    def reject(name: str) -> None:
        raise ValueError(f"non-JSON constant {name}")

    return json.loads(text, parse_constant=reject)


def test_report_folder_and_metrics(conf_dir: Path, tiny_checkpoint: Path, tmp_path: Path) -> None:
    out = tmp_path / "report"
    report = evaluate(
        _cfg(
            conf_dir,
            f"checkpoint={tiny_checkpoint}",
            f"out_dir={out}",
            "connectivity_samples=3",
            "max_iter=3",
            "link_radius_px=8",
            "grid_samples=2",
            "progress=false",
        )
    )
    saved = _strict((out / "metrics.json").read_text())
    assert set(saved["splits"]) == {"val", "test"}
    for split in ("val", "test"):
        m = saved["splits"][split]
        assert m["samples"] == 5 and m["connectivity_samples"] == 3
        assert 0 <= m["connected_single"] <= m["connected_iterative"] <= 1
        assert 1 <= m["mean_inferences"] <= 3
        assert 0 <= m["coverage"] <= 1 and 0 <= m["accuracy"] <= 1
    assert saved["code_version"] and saved["checkpoint"].endswith("last.pt")
    text = (out / "report.md").read_text()
    assert str(tiny_checkpoint.resolve()) in text and saved["code_version"] in text and "regions.png" in text
    assert (out / "regions.png").stat().st_size > 1000
    assert report["splits"]["test"]["samples"] == 5
    assert (
        saved["model_format"] == "pytorch"
        and saved["skipped_splits"] == []
        and saved["evaluate_config"]["out_dir"] == str(out)
    )
    for split in ("val", "test"):  # a file of the paper's random maps: one family, whose figures are the split's
        fam = saved["splits"][split]["families"]
        assert list(fam) == ["random"] and fam["random"]["n"] == 5 and fam["random"]["connectivity_samples"] == 3
        for key in ("iou", "coverage", "connected_single", "connected_iterative", "mean_inferences"):
            assert fam["random"][key] == pytest.approx(saved["splits"][split][key])
    assert "### Per map family: test" in text and "| random | 5 |" in text


def test_segmentation_metrics_definitions() -> None:
    m = segmentation_metrics(np.array([50, 10, 20, 20]))  # tn, fp, fn, tp
    assert m["accuracy"] == pytest.approx(0.7)
    assert m["precision"] == pytest.approx(20 / 30) and m["recall"] == pytest.approx(0.5)
    assert m["f1"] == pytest.approx(40 / 70) and m["iou"] == pytest.approx(0.4)
    assert m["mean_iou"] == pytest.approx((50 / 80 + 0.4) / 2)


def test_path_coverage_counts_cells_within_radius() -> None:
    path = np.array([[0, 0], [5, 0], [10, 0], [31, 0]])
    region = np.array([[0, 3], [20, 0]])
    assert path_coverage(path, region, 10.0) == (3, 4)  # (10,0) is 10 px from (20,0); (31,0) is 11
    assert path_coverage(path, region, 4.0) == (1, 4)
    assert path_coverage(path, np.zeros((0, 2)), 10.0) == (0, 4)


def test_missing_split_fails_before_work(conf_dir: Path, tiny_checkpoint: Path, tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="split must be one of"):
        evaluate(_cfg(conf_dir, f"checkpoint={tiny_checkpoint}", f"out_dir={tmp_path}", "splits=[holdout]"))


# --- the ONNX file, test-only datasets, per-family figures, the working directory ----------------


@pytest.fixture(scope="module")
def tiny_onnx(conf_dir: Path, tiny_checkpoint: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``model.export`` of the tiny checkpoint (no dataset recorded in it)."""
    from model.export import export

    out = tmp_path_factory.mktemp("eval_onnx") / "tiny.onnx"
    with initialize_config_dir(str(conf_dir), version_base="1.3"):
        cfg = compose("export", overrides=[f"checkpoint={tiny_checkpoint}", f"out={out}", "parity_samples=2"])
    export(cfg)
    return out


@pytest.fixture(scope="module")
def test_only_families(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """21 maps of 64 px, 256 points, every family, test split only (``splits.train=0 splits.val=0 splits.test=1``)."""
    from datagen.generate import generate

    out = tmp_path_factory.mktemp("test_only") / "data"
    generate(
        {
            "seed": 5,
            "num_maps": 21,
            "map_size": 64,
            "num_points": 256,
            "num_shards": 1,
            "out_dir": str(out),
            "compression": "none",
            "workers": 1,
            "progress": False,
            "clearance": 1.0,
            "splits": {"train": 0, "val": 0, "test": 1},
            "families": {name: 1.0 for name in FAMILY_NAMES},
        }
    )
    return out


def _numbers(tree: dict, prefix: str = "") -> dict[str, float]:
    """Dotted key -> number of every metric (timings left out: they are not results)."""
    out: dict[str, float] = {}
    for key, value in tree.items():
        if key in ("timings", "net_infer_s_per_sample"):
            continue
        if isinstance(value, dict):
            out.update(_numbers(value, f"{prefix}{key}."))
        elif isinstance(value, (int, float)) or value is None:
            out[f"{prefix}{key}"] = value
    return out


def test_pt_and_its_onnx_export_give_the_same_figures(
    conf_dir: Path, tiny_checkpoint: Path, tiny_onnx: Path, tiny_dataset: Path, tmp_path: Path
) -> None:
    common = (f"dataset={tiny_dataset}", "connectivity_samples=3", "grid_samples=1", *QUICK)
    threads = torch.get_num_threads()
    pt = evaluate(_cfg(conf_dir, f"checkpoint={tiny_checkpoint}", f"out_dir={tmp_path / 'pt'}", *common))
    ox = evaluate(_cfg(conf_dir, f"checkpoint={tiny_onnx}", f"out_dir={tmp_path / 'onnx'}", *common))
    assert torch.get_num_threads() == threads, "threads=1 holds for the evaluation only"
    assert pt["model_format"] == "pytorch" and ox["model_format"] == "onnx"
    assert ox["checkpoint"] == str(tiny_onnx.resolve()) and ox["checkpoint_epoch"] == pt["checkpoint_epoch"]
    assert ox["train_code_version"] == pt["train_code_version"] and ox["export_code_version"]
    assert ox["threshold"] == pt["threshold"] and ox["model_config"] == pt["model_config"]
    a, b = _numbers(pt["splits"]), _numbers(ox["splits"])
    assert a.keys() == b.keys() and "test.families.random.connected_iterative" in a
    for key in a:
        assert b[key] == pytest.approx(a[key], abs=1e-6, nan_ok=True), key
    text = (tmp_path / "onnx" / "report.md").read_text()
    assert "ONNX model (run by the plugin's onnxruntime `OnnxRegionModel`)" in text and str(tiny_onnx.resolve()) in text


def test_onnx_without_dataset_is_refused_naming_the_field(conf_dir: Path, tmp_path: Path) -> None:
    with pytest.raises(
        ValueError, match=r"^config field 'dataset' must be set: the ONNX file .*model\.onnx records no dataset"
    ):
        evaluate(_cfg(conf_dir, f"checkpoint={tmp_path / 'model.onnx'}", f"out_dir={tmp_path / 'out'}"))
    assert not (tmp_path / "out").exists()


def test_test_only_dataset_skips_empty_splits_and_reports_each_family(
    conf_dir: Path, tiny_onnx: Path, test_only_families: Path, tmp_path: Path
) -> None:
    out = tmp_path / "report"
    report = evaluate(
        _cfg(
            conf_dir,
            f"checkpoint={tiny_onnx}",
            f"dataset={test_only_families}",
            f"out_dir={out}",
            "connectivity_samples=2",
            "grid_samples=2",
            *QUICK,
        )
    )  # default splits=[val, test]
    saved = _strict((out / "metrics.json").read_text())
    assert saved["skipped_splits"] == ["val"] and list(saved["splits"]) == ["test"]
    test = saved["splits"]["test"]
    fam = test["families"]
    assert list(fam) == list(FAMILY_NAMES), "all seven families, in FAMILY_NAMES order"
    assert sum(f["n"] for f in fam.values()) == test["samples"] == 21
    assert all(f["connectivity_samples"] == min(f["n"], 2) for f in fam.values()), "connectivity_samples is per family"
    assert test["connectivity_samples"] == sum(f["connectivity_samples"] for f in fam.values())
    for key in ("connected_single", "connected_iterative", "mean_inferences"):  # family-share weighted
        assert test[key] == pytest.approx(sum(f[key] * f["n"] / 21 for f in fam.values()))
    for f in fam.values():
        assert {"accuracy", "precision", "recall", "f1", "iou", "mean_iou", "coverage", "coverage_mean"} <= set(f)
        assert 0 <= f["connected_single"] <= f["connected_iterative"] <= 1
    points = sum(f["points"] for f in fam.values())
    assert points == test["points"] and test["accuracy"] == pytest.approx(
        sum(f["accuracy"] * f["points"] for f in fam.values()) / points
    )
    text = (out / "report.md").read_text()
    assert "- note: split 'val' skipped: the dataset has no val samples" in text
    assert "| metric | test |" in text and "### Per map family: test" in text
    assert all(f"| {name} | {fam[name]['n']} |" in text for name in FAMILY_NAMES)
    assert report["splits"]["test"]["families"]["maze"]["n"] == fam["maze"]["n"]


def test_a_request_whose_splits_are_all_empty_is_refused(
    conf_dir: Path, tiny_onnx: Path, test_only_families: Path, tmp_path: Path
) -> None:
    with pytest.raises(
        DataError,
        match=r"^config field 'splits' = \['train', 'val'\]: dataset .* has no samples in any of them "
        r"\(train 0, val 0, test 21\)$",
    ):
        evaluate(
            _cfg(
                conf_dir,
                f"checkpoint={tiny_onnx}",
                f"dataset={test_only_families}",
                f"out_dir={tmp_path / 'out'}",
                "splits=[train,val]",
            )
        )
    assert not (tmp_path / "out").exists()


def test_cli_writes_only_out_dir_in_the_working_directory(
    tiny_onnx: Path, test_only_families: Path, tmp_path: Path
) -> None:
    work = tmp_path / "work"
    work.mkdir()
    cmd = [
        sys.executable,
        "-m",
        "model.evaluate",
        f"checkpoint={tiny_onnx}",
        f"dataset={test_only_families}",
        "out_dir=reports/mine",
        "splits=[test]",
        "max_samples=4",
        "connectivity_samples=1",
        "grid_samples=1",
        *QUICK,
    ]
    done = subprocess.run(cmd, cwd=work, capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    assert [str(p.relative_to(work)) for p in sorted(work.rglob("*"))] == [
        "reports",
        "reports/mine",
        "reports/mine/metrics.json",
        "reports/mine/regions.png",
        "reports/mine/report.md",
    ]
    assert "| metric | test |" in done.stdout


def test_default_out_dir_is_a_timestamped_folder_under_reports(
    conf_dir: Path, tiny_onnx: Path, test_only_families: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    report = evaluate(
        _cfg(
            conf_dir,
            f"checkpoint={tiny_onnx}",
            f"dataset={test_only_families}",
            "splits=[test]",
            "max_samples=2",
            "connectivity_samples=0",
            "grid_samples=0",
            *QUICK,
        )
    )
    (folder,) = (tmp_path / "reports").iterdir()
    assert [p.name for p in tmp_path.iterdir()] == ["reports"]
    assert report["evaluate_config"]["out_dir"] == f"reports/{folder.name}" and len(folder.name) == len(
        "2024-01-01_00-00-00"
    )
    assert sorted(p.name for p in folder.iterdir()) == ["metrics.json", "report.md"], "grid_samples=0: no picture"
    assert "connected_iterative" not in report["splits"]["test"], "connectivity_samples=0: no netInfer"


def test_connectivity_positions_take_the_first_of_each_family() -> None:
    families = np.array([0, 0, 3, 0, 3, 5, 0, 3])
    assert connectivity_positions(families, 2).tolist() == [0, 1, 2, 4, 5]
    assert connectivity_positions(families, None).tolist() == list(range(8))
    assert connectivity_positions(families, 10).tolist() == list(range(8))


@pytest.mark.parametrize(
    ("override", "field"),
    [
        ("splits=[]", "splits"),
        ("max_samples=0", "max_samples"),
        ("connectivity_samples=-1", "connectivity_samples"),
        ("threshold=1.5", "threshold"),
        ("link_radius_px=0", "link_radius_px"),
        ("grid_split=holdout", "grid_split"),
        ("threads=0", "threads"),
        ("batch_size=0", "batch_size"),
        ("batch_size=2.5", "batch_size"),
        ("coverage_radius_px=-1", "coverage_radius_px"),
        ("workers=-1", "workers"),
    ],
)
def test_bad_values_are_refused_naming_the_field(conf_dir: Path, tmp_path: Path, override: str, field: str) -> None:
    with pytest.raises(ValueError, match=rf"^{field} must "):
        evaluate(_cfg(conf_dir, f"checkpoint={tmp_path / 'missing.pt'}", f"out_dir={tmp_path / 'out'}", override))
    assert not (tmp_path / "out").exists()
