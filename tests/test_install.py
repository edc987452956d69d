"""The project installs anywhere: a current lock, a wheel that carries its configs and networks
and runs the benchmark from an empty folder through its console command."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LOCKCHECK = ROOT / "tools" / "lockcheck.py"
#: One short run of the demo: enough to load the shipped network and every config group.
DEMO_ARGS = [
    "experiment=demo",
    "planners=[namr_rrt]",
    "runs=1",
    "max_time=20",
    "workers=1",
    "pictures.snapshots=false",
    "pictures.trajectories=false",
    "progress=false",
]


def test_lock_is_current_with_pyproject() -> None:
    done = subprocess.run([sys.executable, str(LOCKCHECK)], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr


def test_stale_lock_fails_with_one_line(tmp_path: Path) -> None:
    (tmp_path / "tools").mkdir()
    shutil.copy(LOCKCHECK, tmp_path / "tools" / "lockcheck.py")
    shutil.copy(ROOT / "requirements.txt", tmp_path / "requirements.txt")
    text = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    assert '"tqdm>=4.64",\n]' in text
    (tmp_path / "pyproject.toml").write_text(text.replace('"tqdm>=4.64",\n]', '"tqdm>=4.64",\n    "rich>=13",\n]', 1))
    done = subprocess.run(
        [sys.executable, str(tmp_path / "tools" / "lockcheck.py")], capture_output=True, text=True, check=False
    )
    assert done.returncode == 1
    assert done.stderr.count("\n") == 1 and "make lock" in done.stderr


def test_lock_pins_every_requirement() -> None:
    lines = [ln.strip() for ln in (ROOT / "requirements.txt").read_text(encoding="utf-8").splitlines()]
    reqs = [ln for ln in lines if ln and not ln.startswith("#") and not ln.startswith("-")]
    assert len(reqs) > 30
    assert all("==" in ln and not any(op in ln for op in (">=", "<=", "~=", "!=")) for ln in reqs), reqs
    names = {ln.split("==")[0].lower() for ln in reqs}
    assert {"numpy", "onnxruntime", "hydra-core", "mypy", "ruff", "pytest", "pip", "setuptools"} <= names
    assert "torch" not in names  # installed first by the Makefile's TORCH_SPEC rule, with the lock as constraints


def _build_wheel(out: Path) -> Path:
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation", "-w", str(out), str(ROOT)],
        check=True,
        capture_output=True,
        text=True,
    )
    (wheel,) = out.glob("namr_rrt-*.whl")
    return wheel


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _build_wheel(tmp_path_factory.mktemp("wheel"))


def test_wheel_carries_configs_networks_commands_and_license(wheel: Path) -> None:
    import plugin

    names = set(zipfile.ZipFile(wheel).namelist())
    conf = {p.relative_to(ROOT / "namr_conf").as_posix() for p in (ROOT / "namr_conf").rglob("*.yaml")}
    assert conf and {f"namr_conf/{c}" for c in conf} <= names
    assert {
        "plugin/models/namr_pointnet2.onnx",
        "plugin/models/namr_pointnet2_geodesic.onnx",
        "plugin/models/walker_model.npz",
    } <= names
    dist = f"namr_rrt-{plugin.__version__}.dist-info"
    assert f"{dist}/licenses/LICENSE" in names
    entry = zipfile.ZipFile(wheel).read(f"{dist}/entry_points.txt").decode()
    for command in ("namr-bench", "namr-datagen", "namr-train", "namr-evaluate", "namr-export"):
        assert f"{command} = " in entry
    assert not any(n.startswith("tests/") for n in names)


def test_installed_wheel_runs_the_demo_from_an_empty_folder(wheel: Path, tmp_path: Path) -> None:
    site = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(site), str(wheel)],
        check=True,
        capture_output=True,
        text=True,
    )
    work = tmp_path / "empty"
    work.mkdir()
    env = {**os.environ, "PYTHONPATH": str(site)}
    where = subprocess.run(
        [sys.executable, "-c", "import bench, namr_conf, plugin; print(bench.__file__)"],
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    assert Path(where.stdout.strip()).is_relative_to(site)  # the installed copy, not the clone
    done = subprocess.run(
        [str(site / "bin" / "namr-bench"), *DEMO_ARGS],
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    (record,) = [json.loads(ln) for ln in (work / "outputs" / "demo" / "results.jsonl").read_text().splitlines()]
    assert record["planner"] == "namr_rrt" and record["heuristic"] == "onnx:shipped:namr_pointnet2.onnx"
    assert (work / "outputs" / "demo" / "report.md").is_file()


@pytest.mark.slow
def test_fresh_venv_from_the_lock_runs_the_demo(wheel: Path, tmp_path: Path) -> None:
    """The whole set-up a user does: a new venv, the lock, the wheel, the console command (minutes)."""
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    py = venv / "bin" / "python"
    lock = ROOT / "requirements.txt"
    subprocess.run([str(py), "-m", "pip", "install", "-q", "-c", str(lock), "torch==2.13.0"], check=True)
    subprocess.run([str(py), "-m", "pip", "install", "-q", "-r", str(lock)], check=True)
    subprocess.run([str(py), "-m", "pip", "install", "-q", "--no-deps", str(wheel)], check=True)
    work = tmp_path / "empty"
    work.mkdir()
    done = subprocess.run(
        [str(venv / "bin" / "namr-bench"), *DEMO_ARGS],
        cwd=work,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert (work / "outputs" / "demo" / "results.jsonl").is_file()
