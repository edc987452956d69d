"""model.train: checkpoints, metrics, determinism, kill/resume bit-for-bit, DDP, bad input."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import pytest
import torch
from hydra import compose, initialize_config_dir
from omegaconf import DictConfig

from model.checkpoint import CheckpointError, load_checkpoint, model_from_checkpoint
from model.data import DataError
from model.train import lr_factor, train


def _cfg(conf_dir: Path, *overrides: str) -> DictConfig:
    with initialize_config_dir(str(conf_dir), version_base="1.3"):
        return compose("train", overrides=["experiment=tiny", *overrides])


def _cli(repo_root: Path, *overrides: str) -> list[str]:
    return [
        sys.executable,
        "-m",
        "model.train",
        "experiment=tiny",
        f"hydra.run.dir={repo_root}/outputs/test_train",
        *overrides,
    ]


def _same_weights(a: Path, b: Path) -> None:
    sa, sb = load_checkpoint(a)["model"], load_checkpoint(b)["model"]
    assert sa.keys() == sb.keys()
    for key in sa:
        assert torch.equal(sa[key], sb[key]), key


def test_train_writes_checkpoints_metrics_and_is_deterministic(
    conf_dir: Path, tiny_dataset: Path, tmp_path: Path
) -> None:
    cfg = _cfg(conf_dir, f"dataset={tiny_dataset}", f"out_dir={tmp_path / 'a'}", "epochs=3")
    last = train(cfg)
    lines = [json.loads(line) for line in (tmp_path / "a" / "metrics.jsonl").read_text().splitlines()]
    assert [m["epoch"] for m in lines] == [1, 2, 3] and lines[-1] == last
    for key in ("train_loss", "val_loss", "val_iou", "clouds_per_s"):
        assert key in last
    assert lines[-1]["train_loss"] < lines[0]["train_loss"]
    ckpt = load_checkpoint(tmp_path / "a" / "last.pt")  # weights_only=True inside
    assert ckpt["epoch"] == 3 and json.loads(ckpt["dataset"])["num_points"] == 256
    assert json.loads(ckpt["train_config"])["epochs"] == 3
    model, config = model_from_checkpoint(ckpt)
    assert config.levels[0].npoint == 32
    best = load_checkpoint(tmp_path / "a" / "best.pt")
    assert best["best_iou"] == max(m["val_iou"] for m in lines if m["val_iou"] is not None) or best["best_iou"] == -1.0
    assert list((tmp_path / "a" / "prepared").glob("train-*.npz"))
    # same seed, same prepared clouds -> identical weights (features are computed once per run:
    # cv2's precise distance transform is not bit-reproducible between calls, see docs/model.md)
    cache = tmp_path / "a" / "prepared"
    train(_cfg(conf_dir, f"dataset={tiny_dataset}", f"out_dir={tmp_path / 'b'}", "epochs=3", f"cache_dir={cache}"))
    _same_weights(tmp_path / "a" / "last.pt", tmp_path / "b" / "last.pt")


def test_sigkill_then_resume_matches_uninterrupted_run(
    repo_root: Path, conf_dir: Path, tiny_dataset: Path, tmp_path: Path
) -> None:
    epochs = 5
    train(_cfg(conf_dir, f"dataset={tiny_dataset}", f"out_dir={tmp_path / 'full'}", f"epochs={epochs}"))
    out = tmp_path / "killed"
    cache = f"cache_dir={tmp_path / 'full' / 'prepared'}"  # same prepared clouds as the full run
    proc = subprocess.Popen(
        _cli(repo_root, f"dataset={tiny_dataset}", f"out_dir={out}", f"epochs={epochs}", cache),
        cwd=repo_root,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    metrics = out / "metrics.jsonl"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if (out / "last.pt").is_file():  # epoch 1 finished
            break
        time.sleep(0.005)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    stopped = load_checkpoint(out / "last.pt")["epoch"]
    assert 1 <= stopped < epochs, "the run was not interrupted mid-way"
    done = subprocess.run(
        _cli(repo_root, f"dataset={tiny_dataset}", f"out_dir={out}", f"epochs={epochs}", cache, "resume=true"),
        cwd=repo_root,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    _same_weights(tmp_path / "full" / "last.pt", out / "last.pt")
    full_lines = [json.loads(x) for x in (tmp_path / "full" / "metrics.jsonl").read_text().splitlines()]
    resumed = [json.loads(x) for x in metrics.read_text().splitlines()]
    assert [m["epoch"] for m in resumed] == list(range(1, epochs + 1))
    assert [m["val_loss"] for m in resumed] == [m["val_loss"] for m in full_lines]


def test_ddp_two_cpu_processes(repo_root: Path, tiny_dataset: Path, tmp_path: Path) -> None:
    out = tmp_path / "ddp"
    cmd = [
        sys.executable,
        "-m",
        "torch.distributed.run",
        "--nproc_per_node=2",
        "--master_port=29517",
        "-m",
        "model.train",
    ]
    cmd += _cli(repo_root, f"dataset={tiny_dataset}", f"out_dir={out}", "epochs=2", "batch_size=2")[3:]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    done = subprocess.run(cmd, cwd=repo_root, capture_output=True, text=True, timeout=300, env=env)
    assert done.returncode == 0, done.stderr[-3000:]
    lines = [json.loads(x) for x in (out / "metrics.jsonl").read_text().splitlines()]
    assert [m["world_size"] for m in lines] == [2, 2]
    ckpt = load_checkpoint(out / "last.pt")
    assert ckpt["rng_torch"].shape[0] == 2  # one RNG stream per rank, for resuming
    model_from_checkpoint(ckpt)


def test_bad_inputs_fail_early_with_a_named_cause(conf_dir: Path, tiny_dataset: Path, tmp_path: Path) -> None:
    with pytest.raises(DataError, match="batch_size=500 .* 'train' split"):
        train(_cfg(conf_dir, f"dataset={tiny_dataset}", f"out_dir={tmp_path / 'x'}", "batch_size=500"))
    foreign = tmp_path / "foreign.h5"
    with h5py.File(foreign, "w") as f:
        f.attrs["format"] = "something-else"
    with pytest.raises(DataError, match="foreign.h5"):
        train(_cfg(conf_dir, f"dataset={foreign}", f"out_dir={tmp_path / 'y'}"))
    with pytest.raises(ValueError, match="optimizer.lr"):
        train(_cfg(conf_dir, f"dataset={tiny_dataset}", "optimizer.lr=-1"))
    with pytest.raises(CheckpointError, match="does not exist"):
        train(_cfg(conf_dir, f"dataset={tiny_dataset}", f"out_dir={tmp_path / 'none'}", "resume=true"))
    train(_cfg(conf_dir, f"dataset={tiny_dataset}", f"out_dir={tmp_path / 'z'}", "epochs=1"))
    with pytest.raises(CheckpointError, match="another model config: head_width"):
        train(
            _cfg(conf_dir, f"dataset={tiny_dataset}", f"out_dir={tmp_path / 'z'}", "resume=true", "model.head_width=4")
        )


def test_missing_split_is_named(conf_dir: Path, tmp_path: Path) -> None:
    from datagen.generate import generate

    out = tmp_path / "noval"
    generate(
        {
            "num_maps": 10,
            "map_size": 64,
            "num_points": 256,
            "num_shards": 1,
            "out_dir": str(out),
            "splits": {"train": 0.9, "val": 0.0, "test": 0.1},
            "compression": "none",
            "workers": 1,
            "progress": False,
        }
    )
    with pytest.raises(DataError, match="no 'val' split"):
        train(_cfg(conf_dir, f"dataset={out}", f"out_dir={tmp_path / 'r'}", "batch_size=2"))


@pytest.mark.parametrize(
    ("attr", "message"),
    [("format_version", "format_version .*99"), ("feature_schema_version", "feature_schema_version 99")],
)
def test_dataset_of_another_version_is_refused(
    conf_dir: Path, tiny_dataset: Path, tmp_path: Path, attr: str, message: str
) -> None:
    copy = tmp_path / "data"
    shutil.copytree(tiny_dataset, copy)
    for path in copy.glob("*.h5"):
        with h5py.File(path, "r+") as f:
            f.attrs[attr] = 99
    with pytest.raises(DataError, match=message):
        train(_cfg(conf_dir, f"dataset={copy}", f"out_dir={tmp_path / 'run'}"))
    assert not (tmp_path / "run").exists()


def test_cosine_schedule_with_warmup() -> None:
    cfg = DictConfig({"name": "cosine", "min_lr_ratio": 0.1, "step_size": 1, "gamma": 1.0})
    assert lr_factor(0, 100, 10, cfg) == pytest.approx(0.1)
    assert lr_factor(10, 100, 10, cfg) == pytest.approx(1.0)
    assert lr_factor(100, 100, 10, cfg) == pytest.approx(0.1)
    assert lr_factor(55, 100, 10, cfg) == pytest.approx(0.55)


def test_init_starts_from_weights_and_patience_stops(conf_dir: Path, tiny_dataset: Path, tmp_path: Path) -> None:
    base = tmp_path / "base"
    train(_cfg(conf_dir, f"dataset={tiny_dataset}", f"out_dir={base}", "epochs=1"))
    cache = f"cache_dir={base / 'prepared'}"
    # one epoch at lr ~0 keeps the initial weights (batch-norm running statistics still move)
    tuned = tmp_path / "tuned"
    train(
        _cfg(
            conf_dir,
            f"dataset={tiny_dataset}",
            f"out_dir={tuned}",
            "epochs=1",
            f"init={base / 'last.pt'}",
            "optimizer.lr=1e-12",
            cache,
        )
    )
    a, b = load_checkpoint(base / "last.pt")["model"], load_checkpoint(tuned / "last.pt")["model"]
    assert all(
        torch.allclose(a[k].float(), b[k].float(), atol=1e-6)
        for k in a
        if "running" not in k and a[k].is_floating_point()
    )
    assert load_checkpoint(tuned / "last.pt")["epoch"] == 1  # a new run: epochs count from 1
    # patience: at lr ~0 the val IoU cannot rise after epoch 1, so the run stops after 1 + patience
    stopped = tmp_path / "stopped"
    train(
        _cfg(
            conf_dir,
            f"dataset={tiny_dataset}",
            f"out_dir={stopped}",
            "epochs=6",
            "patience=2",
            f"init={base / 'last.pt'}",
            "optimizer.lr=1e-12",
            cache,
        )
    )
    lines = (stopped / "metrics.jsonl").read_text().splitlines()
    assert len(lines) == 3
    with pytest.raises(ValueError, match="^patience must be >= 1, got 0$"):
        train(_cfg(conf_dir, f"dataset={tiny_dataset}", f"out_dir={tmp_path / 'x'}", "patience=0"))
    with pytest.raises(ValueError, match="^init = "):
        train(_cfg(conf_dir, f"dataset={tiny_dataset}", f"out_dir={tmp_path / 'y'}", f"init={tmp_path / 'none.pt'}"))


def test_a_torn_last_metrics_line_is_dropped_and_a_bad_one_named(tmp_path: Path) -> None:
    from model.checkpoint import CheckpointError
    from model.train import _truncate_metrics

    path = tmp_path / "metrics.jsonl"
    path.write_text('{"epoch": 1, "lr": 0.001}\n{"epoch": 2, "lr": 0.001}\n{"epoch": 3, "l')
    _truncate_metrics(path, 2)
    assert path.read_text() == '{"epoch": 1, "lr": 0.001}\n{"epoch": 2, "lr": 0.001}\n'
    path.write_bytes(b'{"epoch": 1}\n{"epo\xff\n{"epoch": 2}\n')
    with pytest.raises(CheckpointError, match=r"metrics.jsonl:2: not a metrics record"):
        _truncate_metrics(path, 2)


def test_a_failed_checkpoint_write_keeps_the_previous_one_and_leaves_no_tmp(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import errno

    import torch

    from model.checkpoint import CheckpointError, save_atomic

    path = tmp_path / "last.pt"
    save_atomic({"epoch": 1}, path)

    def full(*args: object, **kwargs: object) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(torch, "save", full)
    with pytest.raises(
        CheckpointError, match=r"could not write .*last.pt \(no space left on device\); the previous last.pt is kept"
    ):
        save_atomic({"epoch": 2}, path)
    monkeypatch.undo()
    assert torch.load(path, weights_only=True) == {"epoch": 1}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["last.pt"]
