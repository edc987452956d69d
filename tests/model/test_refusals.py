"""model.train / evaluate / export refusals (issue 14): one-line errors, unknown keys, an earlier
run in out_dir, an export that fails parity or targets a directory, a corrupt training cache."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import DictConfig

from datagen.cli import check_config_keys, run_stage
from datagen.config import ConfigError
from model import export as export_mod
from model.checkpoint import load_checkpoint
from model.data import DataError, load_cloudset
from model.evaluate import evaluate
from model.export import ParityError, export
from model.train import OutputExistsError, train

RUN_FILES = ("last.pt", "best.pt", "metrics.jsonl")


def _cfg(conf_dir: Path, name: str, *overrides: str) -> DictConfig:
    with initialize_config_dir(str(conf_dir), version_base="1.3"):
        return compose(name, overrides=list(overrides))


def _cli(repo_root: Path, tmp_path: Path, module: str, *overrides: str) -> subprocess.CompletedProcess[str]:
    cmd = [sys.executable, "-m", module, *overrides, f"hydra.run.dir={tmp_path / 'hydra'}"]
    return subprocess.run(cmd, cwd=repo_root, capture_output=True, text=True, timeout=180)


def _one_error_line(done: subprocess.CompletedProcess[str], stage: str) -> str:
    """The single stderr line of a refused run (exit status 1), without the ``<stage>: error: `` prefix."""
    assert done.returncode == 1, done.stderr[-2000:]
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{stage}: error: "), done.stderr[-2000:]
    return lines[0][len(f"{stage}: error: ") :]


@pytest.fixture()
def earlier_run(tiny_checkpoint: Path, tmp_path: Path) -> Path:
    """A copy of the tiny run's last.pt, best.pt and metrics.jsonl (an out_dir of an earlier run)."""
    out = tmp_path / "run"
    out.mkdir()
    for name in RUN_FILES:
        shutil.copy2(tiny_checkpoint.parent / name, out / name)
    return out


# --- model.train: an out_dir that holds an earlier run -----------------------------------------


def test_train_refuses_an_earlier_run_in_one_line_before_any_work(
    repo_root: Path, tiny_dataset: Path, earlier_run: Path, tmp_path: Path
) -> None:
    before = {name: (earlier_run / name).read_bytes() for name in RUN_FILES}
    done = _cli(
        repo_root, tmp_path, "model.train", "experiment=tiny", f"dataset={tiny_dataset}", f"out_dir={earlier_run}"
    )
    message = _one_error_line(done, "model.train")
    assert message == (
        f"out_dir {earlier_run} holds an earlier run (last.pt, best.pt, metrics.jsonl): continue it with "
        f"resume=true, choose another out_dir, or replace it with overwrite=true"
    )
    assert {name: (earlier_run / name).read_bytes() for name in RUN_FILES} == before
    assert sorted(p.name for p in earlier_run.iterdir()) == sorted(RUN_FILES), "no config.yaml, no prepared/"


def test_a_second_train_run_on_one_out_dir_is_refused(conf_dir: Path, tiny_dataset: Path, tmp_path: Path) -> None:
    from model.train import LOCK_FILE
    from plugin.filelock import FileLock

    with FileLock(tmp_path / LOCK_FILE):  # as a first run holds it while it trains
        with pytest.raises(
            OutputExistsError, match=rf"out_dir {tmp_path} is in use: another model.train run \(pid \d+\)"
        ):
            train(_cfg(conf_dir, "train", "experiment=tiny", f"dataset={tiny_dataset}", f"out_dir={tmp_path}"))
    assert sorted(p.name for p in tmp_path.iterdir()) == []  # nothing written, the lock gone with its holder


def test_train_refuses_any_single_file_of_an_earlier_run(conf_dir: Path, tiny_dataset: Path, tmp_path: Path) -> None:
    (tmp_path / "metrics.jsonl").write_text('{"epoch": 1}\n')
    with pytest.raises(OutputExistsError, match=r"\(metrics\.jsonl\): continue it with resume=true"):
        train(_cfg(conf_dir, "train", "experiment=tiny", f"dataset={tiny_dataset}", f"out_dir={tmp_path}"))
    assert (tmp_path / "metrics.jsonl").read_text() == '{"epoch": 1}\n'


def test_overwrite_true_replaces_the_earlier_run(
    conf_dir: Path, tiny_dataset: Path, tiny_checkpoint: Path, earlier_run: Path
) -> None:
    cache = f"cache_dir={tiny_checkpoint.parent / 'prepared'}"  # the tiny run's prepared clouds: no pre-pass
    train(
        _cfg(
            conf_dir,
            "train",
            "experiment=tiny",
            f"dataset={tiny_dataset}",
            f"out_dir={earlier_run}",
            "epochs=1",
            "overwrite=true",
            cache,
        )
    )
    lines = [json.loads(line) for line in (earlier_run / "metrics.jsonl").read_text().splitlines()]
    assert [m["epoch"] for m in lines] == [1]
    assert load_checkpoint(earlier_run / "last.pt")["epoch"] == 1
    if (earlier_run / "best.pt").exists():  # written again only when the val IoU is defined
        assert load_checkpoint(earlier_run / "best.pt")["epoch"] == 1


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (["overwrite=true", "resume=true"], "'resume' and 'overwrite' exclude each other"),
        (["overwrite=yes"], "^overwrite must be true or false, got 'yes'$"),
    ],
)
def test_overwrite_is_validated(
    conf_dir: Path, tiny_dataset: Path, tmp_path: Path, overrides: list[str], message: str
) -> None:
    with pytest.raises(ValueError, match=message):
        train(_cfg(conf_dir, "train", "experiment=tiny", f"dataset={tiny_dataset}", f"out_dir={tmp_path}", *overrides))


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("optimizer.lr=-1", "optimizer.lr must be > 0, got -1.0"),
        ("optimizer.name=adam", "optimizer.name must be one of ['sgd', 'adamw'], got 'adam'"),
        ("optimizer.momentum=1.0", "optimizer.momentum must be < 1, got 1.0"),
        ("epochs=0", "epochs must be >= 1, got 0"),
        ("batch_size=2.5", "batch_size must be an integer, got 2.5"),
        ("threshold=1.0", "threshold must be < 1, got 1.0"),
        ("patience=0", "patience must be >= 1, got 0"),
        ("scheduler.name=linear", "scheduler.name must be one of ['constant', 'cosine', 'step'], got 'linear'"),
        ("scheduler.warmup_epochs=5", "scheduler.warmup_epochs must be in [0, epochs=2), got 5"),
    ],
)
def test_a_bad_train_setting_is_one_line_naming_it_before_any_output(
    conf_dir: Path, tiny_dataset: Path, tmp_path: Path, override: str, message: str
) -> None:
    out_dir = tmp_path / "run"
    overrides = ("experiment=tiny", f"dataset={tiny_dataset}", f"out_dir={out_dir}", "epochs=2", override)
    with pytest.raises(ValueError) as err:
        train(_cfg(conf_dir, "train", *overrides))
    assert str(err.value) == message
    assert not out_dir.exists()


# --- one-line errors and unknown keys, for the three stages -------------------------------------


def test_unknown_key_on_the_command_line_is_one_line_naming_it(
    repo_root: Path, tiny_dataset: Path, tmp_path: Path
) -> None:
    done = _cli(
        repo_root,
        tmp_path,
        "model.train",
        "experiment=tiny",
        f"dataset={tiny_dataset}",
        f"out_dir={tmp_path / 'run'}",
        "+colour=red",
    )
    assert _one_error_line(done, "model.train").startswith("unknown config field(s) 'colour'; known: ")
    assert not (tmp_path / "run").exists()


def test_a_bad_model_field_on_the_command_line_is_one_line_naming_it(
    repo_root: Path, tiny_dataset: Path, tmp_path: Path
) -> None:
    done = _cli(
        repo_root,
        tmp_path,
        "model.train",
        "experiment=tiny",
        f"dataset={tiny_dataset}",
        f"out_dir={tmp_path / 'run'}",
        "model.dropout=1.5",
    )
    assert _one_error_line(done, "model.train") == "model.dropout must be < 1, got 1.5"
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize(
    ("name", "overrides", "unknown"),
    [
        ("train", ["experiment=tiny", "dataset=d", "+optimizer.colour=red"], "'optimizer.colour'"),
        ("evaluate", ["checkpoint=x.pt", "+colour=red"], "'colour'"),
        ("export", ["checkpoint=x.pt", "out=x.onnx", "+colour=red", "+shape=round"], "'colour', 'shape'"),
    ],
)
def test_unknown_keys_are_named_before_any_work(conf_dir: Path, name: str, overrides: list[str], unknown: str) -> None:
    stage = {"train": train, "evaluate": evaluate, "export": export}[name]
    with pytest.raises(ConfigError, match=rf"^unknown config field\(s\) {unknown}; known: "):
        stage(_cfg(conf_dir, name, *overrides))  # x.pt does not exist: the keys are checked first


@pytest.mark.parametrize(
    ("name", "overrides"),
    [
        ("train", ["experiment=tiny", "dataset=d"]),
        ("train", ["experiment=cpu_short", "dataset=d", "model.head_width=16"]),
        ("evaluate", ["checkpoint=c.pt"]),
        ("export", ["checkpoint=c.pt", "out=m.onnx"]),
    ],
)
def test_shipped_configs_pass_the_key_check(conf_dir: Path, name: str, overrides: list[str]) -> None:
    check_config_keys(_cfg(conf_dir, name, *overrides), name)


def test_unset_mandatory_values_are_named(conf_dir: Path) -> None:
    with pytest.raises(
        ConfigError, match=r"^config field\(s\) 'checkpoint', 'out' must be set, e\.g\. checkpoint=\.\.\.$"
    ):
        export(_cfg(conf_dir, "export"))


def test_run_stage_turns_a_user_error_into_one_line_and_status_1(capsys: pytest.CaptureFixture[str]) -> None:
    def stage(cfg: DictConfig) -> None:
        raise ValueError("first line\n  second line")

    with pytest.raises(SystemExit) as info:
        run_stage("model.demo", stage, DictConfig({}), (ValueError,))
    assert info.value.code == 1
    assert capsys.readouterr().err == "model.demo: error: first line second line\n"
    with pytest.raises(KeyError):  # not a user error: the traceback stays
        run_stage("model.demo", lambda cfg: {}["x"], DictConfig({}), (ValueError,))


# --- model.export: a failed export never replaces a good file -----------------------------------


def test_failed_parity_keeps_the_previous_onnx_file(
    conf_dir: Path, tiny_checkpoint: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "model.onnx"
    out.write_bytes(b"the good model of yesterday")

    def disagree(*args: object, **kwargs: object) -> dict[str, float]:
        raise ParityError("onnxruntime vs PyTorch: max |dp| 0.5 (limit 0.0001), 3 label flips")

    monkeypatch.setattr(export_mod, "check_parity", disagree)
    with pytest.raises(ParityError):
        export(_cfg(conf_dir, "export", f"checkpoint={tiny_checkpoint}", f"out={out}", "parity_samples=2"))
    assert out.read_bytes() == b"the good model of yesterday"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model.onnx"], "no .tmp left"


def test_export_to_a_directory_is_refused_in_one_line(repo_root: Path, tiny_checkpoint: Path, tmp_path: Path) -> None:
    target = tmp_path / "models"
    target.mkdir()
    done = _cli(repo_root, tmp_path, "model.export", f"checkpoint={tiny_checkpoint}", f"out={target}")
    message = _one_error_line(done, "model.export")
    assert message == (
        f"config field 'out' = {str(target)!r} is a directory; give the .onnx file to write, e.g. out={target / 'model.onnx'}"
    )
    assert list(target.iterdir()) == [] and not list(tmp_path.glob("*.tmp"))


# --- model.train: a corrupt cache of prepared clouds ---------------------------------------------


def test_unreadable_cache_file_is_named(tmp_path: Path) -> None:
    bad = tmp_path / "train-0123-rank0of1.npz"
    bad.write_bytes(b"not a zip file")
    with pytest.raises(DataError, match=rf"^cache file {re.escape(str(bad))} is unreadable \(ValueError: "):
        load_cloudset(bad)


def test_corrupt_cache_is_rebuilt_with_a_one_line_notice(
    conf_dir: Path, tiny_dataset: Path, tiny_checkpoint: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cache = tmp_path / "prepared"
    shutil.copytree(tiny_checkpoint.parent / "prepared", cache)
    (train_file,) = cache.glob("train-*.npz")
    (val_file,) = cache.glob("val-*.npz")
    train_file.write_bytes(b"garbage")
    val_file.write_bytes(val_file.read_bytes()[: val_file.stat().st_size // 2])  # truncated
    capsys.readouterr()
    train(
        _cfg(
            conf_dir,
            "train",
            "experiment=tiny",
            f"dataset={tiny_dataset}",
            f"out_dir={tmp_path / 'run'}",
            "epochs=1",
            f"cache_dir={cache}",
        )
    )
    notices = [line for line in capsys.readouterr().err.splitlines() if "cache file" in line]
    assert len(notices) == 2 and all(line.endswith("; rebuilding it") for line in notices), notices
    assert str(train_file) in notices[0] and str(val_file) in notices[1]
    assert len(load_cloudset(train_file)) == 38 and len(load_cloudset(val_file)) == 5  # rebuilt in place
