"""Evaluate a region network: ``python -m model.evaluate checkpoint=<.pt|.onnx> [dataset=...]`` (``conf/evaluate.yaml``).

``checkpoint`` is a PyTorch checkpoint (``model.train``) or an ONNX file (``model.export``, what
the planner plugin runs; predictions then come from :class:`plugin.guidance.onnx_model.OnnxRegionModel`).
Both go through the same code below, so their figures compare directly.

Writes a report folder (``out_dir``): ``metrics.json``, ``report.md`` and ``regions.png``
(predicted vs true region on test maps). Per split, and per map family within each split:

- point metrics at the threshold: accuracy, precision, recall, F1, IoU of the region class, mean IoU;
- ``coverage``: share of A* path cells within ``coverage_radius_px`` of a predicted region point
  (pooled over the split; ``coverage_mean`` averages per sample);
- ``connected_single`` / ``connected_iterative``: share of samples whose predicted region connects
  start and goal by BFS after the first inference / within ``max_iter`` inferences (iterative
  re-inference), both from :func:`plugin.guidance.region.net_infer` with the network as predictor,
  on the first ``connectivity_samples`` samples *of each family*; the split's figure weights each
  family's rate by the family's share of the split (the plain share when the split has one family).

Splits of the dataset that are empty (a test-only file) are skipped with a note; a request whose
splits are all empty is refused.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import hydra
import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from datagen.cli import CONF_DIR, check_config_keys, run_stage, writable_dir
from datagen.families import FAMILY_NAMES
from datagen.schema import SPLITS
from model.checkpoint import CheckpointError, checkpoint_json, code_version, load_checkpoint, model_from_checkpoint
from model.data import CloudSet, DataError, dataset_info, open_checked, prepare_split
from model.pointnet2 import PointNet2Seg
from model.train import segmentation_metrics
from plugin.guidance.features import clearance_map
from plugin.guidance.onnx_model import OnnxRegionModel
from plugin.guidance.pointnet_indices import compute_indices
from plugin.guidance.region import Predictor, net_infer
from plugin.params import param, settings_from_config, validate

#: Rows of the per-split table of report.md (keys of ``metrics.json["splits"][split]``).
SPLIT_KEYS = (
    "samples",
    "accuracy",
    "precision",
    "recall",
    "f1",
    "iou",
    "mean_iou",
    "coverage",
    "coverage_mean",
    "connected_single",
    "connected_iterative",
    "mean_inferences",
)
#: Columns of the per-family tables of report.md (keys of ``...[split]["families"][family]``).
FAMILY_KEYS = (
    "n",
    "accuracy",
    "precision",
    "recall",
    "f1",
    "iou",
    "mean_iou",
    "coverage",
    "connected_single",
    "connected_iterative",
    "mean_inferences",
    "connectivity_samples",
)


def torch_predictor(model: PointNet2Seg, device: torch.device | str = "cpu") -> Predictor:
    """A :data:`plugin.guidance.region.Predictor` backed by the PyTorch model (indices from the plugin)."""
    levels = model.config.index_levels()

    @torch.no_grad()
    def predict(features: np.ndarray, points: np.ndarray) -> np.ndarray:
        idx = compute_indices(features[:, :2], levels)
        feed = {k: torch.from_numpy(v[None]).to(device) for k, v in idx.items()}
        return model.region_prob(torch.from_numpy(features[None]).to(device), feed)[0].cpu().numpy()

    return predict


@torch.no_grad()
def predict_clouds(model: PointNet2Seg, data: CloudSet, batch_size: int, device: torch.device) -> np.ndarray:
    """``(n, N)`` float32 region probabilities of the stored clouds."""
    out = []
    for lo in range(0, len(data), batch_size):
        feats, idx, _ = data.batch(np.arange(lo, min(lo + batch_size, len(data))), device)
        out.append(model.region_prob(feats, idx).float().cpu().numpy())
    return np.concatenate(out)


def onnx_predict_clouds(model: OnnxRegionModel, data: CloudSet, batch_size: int) -> np.ndarray:
    """``(n, N)`` float32 region probabilities from the plugin's ONNX model (it computes its own indices)."""
    out = [model.predict_batch(data.features[lo : lo + batch_size]) for lo in range(0, len(data), batch_size)]
    return np.concatenate(out)


@dataclass
class RegionNet:
    """The network under evaluation, a PyTorch checkpoint or the plugin's ONNX model.

    Attributes:
        format: ``"pytorch"`` or ``"onnx"``.
        path: the file.
        levels: ``compute_indices`` levels of the network.
        num_points: cloud size it was trained on.
        threshold: the file's region threshold.
        dataset: the dataset path recorded in the file (``None`` for ONNX: the export keeps none).
        trained_on: ``map_size`` / ``label_radius`` / ``num_points`` of its training data, as recorded.
        info: report fields (``checkpoint_epoch``, ``train_code_version``, ``model_config``, ...).
        probabilities: ``(CloudSet, batch_size) -> (n, N)`` probabilities of prepared clouds.
        predictor: the :data:`plugin.guidance.region.Predictor` given to ``net_infer``.
        feature_set: the network's input features (``paper`` or ``geodesic``).
    """

    format: str
    path: Path
    levels: list[dict[str, Any]]
    num_points: int
    threshold: float
    dataset: str | None
    trained_on: dict[str, Any]
    info: dict[str, Any]
    probabilities: Callable[[CloudSet, int], np.ndarray]
    predictor: Predictor
    feature_set: str = "paper"


def _cpu_count() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def load_net(path: str | Path, device: str = "auto", threads: int | None = None) -> RegionNet:
    """Open a ``.pt`` checkpoint (PyTorch on ``device``) or a ``.onnx`` export (onnxruntime, CPU).

    ``threads`` sets onnxruntime's intra-op threads (``None`` = every core); PyTorch's thread count
    is the caller's to set (``torch.set_num_threads``, as :func:`evaluate` does).

    Raises:
        CheckpointError: a missing or unusable file (``plugin``'s ``ModelError`` for a bad ONNX file).
        ValueError: ``device`` is not a torch device.
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(
            f"config field 'checkpoint': {path} does not exist (a .pt from model.train or a .onnx from model.export)"
        )
    if path.suffix.lower() == ".onnx":
        model = OnnxRegionModel(path, threads=int(threads) if threads is not None else _cpu_count())
        meta = model.metadata
        epoch = meta.get("checkpoint_epoch")
        return RegionNet(
            format="onnx",
            path=path,
            levels=model.levels,
            num_points=model.num_points,
            threshold=model.threshold,
            dataset=None,
            trained_on={"map_size": model.map_size, "label_radius": model.label_radius, "num_points": model.num_points},
            info={
                "checkpoint_epoch": int(epoch) if epoch is not None else None,
                "train_code_version": meta.get("train_code_version"),
                "export_code_version": meta.get("export_code_version"),
                "model_config": model.model_config,
            },
            probabilities=lambda data, batch: onnx_predict_clouds(model, data, batch),
            predictor=model.predict,
            feature_set=model.feature_set,
        )
    ckpt = load_checkpoint(path)
    torch_model, config = model_from_checkpoint(ckpt)
    try:
        dev = torch.device(
            "cuda" if device == "auto" and torch.cuda.is_available() else ("cpu" if device == "auto" else device)
        )
    except (RuntimeError, TypeError) as err:
        raise ValueError(
            f"config field 'device' = {device!r} is not a torch device (auto, cpu, cuda, cuda:0, ...): {err}"
        ) from None
    torch_model.to(dev)
    info = checkpoint_json(ckpt, "dataset")
    return RegionNet(
        format="pytorch",
        path=path,
        levels=config.index_levels(),
        num_points=int(info["num_points"]),
        threshold=float(ckpt["threshold"]),
        dataset=str(info["path"]),
        trained_on={
            "map_size": info.get("map_size"),
            "label_radius": info.get("label_radius"),
            "num_points": int(info["num_points"]),
        },
        info={
            "checkpoint_epoch": int(ckpt["epoch"]),
            "train_code_version": ckpt["code_version"],
            "model_config": config.to_dict(),
        },
        probabilities=lambda data, batch: predict_clouds(torch_model, data, batch, dev),
        predictor=torch_predictor(torch_model, dev),
        feature_set=config.features,
    )


def path_coverage(path: np.ndarray, region_points: np.ndarray, radius_px: float) -> tuple[int, int]:
    """``(covered, total)`` A* path cells within ``radius_px`` of any region point.

    Args:
        path: ``(K, 2)`` path cells, px.
        region_points: ``(P, 2)`` px of the predicted region (may be empty).
        radius_px: coverage radius, px.
    """
    if region_points.shape[0] == 0:
        return 0, int(path.shape[0])
    d = torch.cdist(torch.from_numpy(path.astype(np.float32)), torch.from_numpy(region_points.astype(np.float32)))
    return int((d.min(dim=1).values <= radius_px).sum()), int(path.shape[0])


def connectivity_positions(families: np.ndarray, per_family: int | None) -> np.ndarray:
    """Ascending positions of the samples run through ``net_infer``: the first ``per_family`` of each family.

    Args:
        families: ``(n,)`` family code of each evaluated sample, in split order.
        per_family: cap per family (``None`` = every sample).
    """
    if per_family is None:
        return np.arange(families.size)
    chosen = [np.flatnonzero(families == code)[:per_family] for code in np.unique(families)]
    return np.sort(np.concatenate(chosen)) if chosen else np.zeros(0, dtype=np.int64)


def _point_and_coverage(
    pred: np.ndarray, truth: np.ndarray, covered: np.ndarray, per_sample: np.ndarray
) -> dict[str, Any]:
    """Point metrics and coverage of a group of samples (rows of the split's arrays)."""
    confusion = np.array([(~pred & ~truth).sum(), (pred & ~truth).sum(), (~pred & truth).sum(), (pred & truth).sum()])
    out: dict[str, Any] = {"points": int(truth.size), **segmentation_metrics(confusion)}
    out["coverage"] = float(covered[:, 0].sum() / max(1, covered[:, 1].sum()))
    out["coverage_mean"] = float(np.nanmean(per_sample)) if np.isfinite(per_sample).any() else math.nan
    return out


def evaluate_split(
    net: RegionNet, ds: Any, split: str, cfg: DictConfig, threshold: float
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Metrics of one split (with its ``families`` section) and the arrays the picture needs."""
    timings: dict[str, float] = {}
    t_split = time.perf_counter()
    rows = ds.indices(split)
    if rows.size == 0:
        raise DataError(f"dataset has no {split!r} split (0 samples)")
    count = rows.size if cfg.max_samples is None else min(rows.size, int(cfg.max_samples))
    arrays = ds.load_split(split, in_memory=False)
    small = {
        name: np.asarray(arrays[name][:count]) for name in ("points", "labels", "start", "goal", "path", "path_len")
    }
    small["maps"] = arrays["maps"]
    families = np.asarray(ds.family_codes[rows[:count]], dtype=np.int64)
    t0 = time.perf_counter()
    data = prepare_split(
        small,
        net.levels,
        workers=int(cfg.workers),
        desc=f"{split} prepare",
        progress=bool(cfg.progress),
        feature_set=net.feature_set,
    )
    timings["prepare_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    probs = net.probabilities(data, int(cfg.batch_size))
    timings["predict_s"] = time.perf_counter() - t0
    pred = probs >= threshold
    truth = data.labels.astype(bool)

    covered = np.zeros((count, 2), dtype=np.int64)
    per_sample = np.full(count, math.nan)
    for i in range(count):
        path = small["path"][i, : int(small["path_len"][i])]
        c, t = path_coverage(path, small["points"][i][pred[i]], float(cfg.coverage_radius_px))
        covered[i] = (c, t)
        if t:
            per_sample[i] = c / t
    metrics: dict[str, Any] = {"samples": int(count), **_point_and_coverage(pred, truth, covered, per_sample)}

    per_family = None if cfg.connectivity_samples is None else int(cfg.connectivity_samples)
    chosen = connectivity_positions(families, per_family) if per_family != 0 else np.zeros(0, dtype=np.int64)
    single = np.zeros(count, dtype=bool)
    iterative = np.zeros(count, dtype=bool)
    inferences = np.zeros(count, dtype=np.int64)
    t0 = time.perf_counter()
    for i in tqdm(chosen, desc=f"{split} netInfer", disable=not cfg.progress, leave=False):
        free = np.asarray(arrays["maps"][int(i)]).astype(bool)
        start = (int(small["start"][i][0]), int(small["start"][i][1]))
        goal = (int(small["goal"][i][0]), int(small["goal"][i][1]))
        result = net_infer(
            net.predictor,
            free,
            start,
            goal,
            num_points=int(small["points"].shape[1]),
            threshold=threshold,
            max_iter=int(cfg.max_iter),
            link_radius_px=float(cfg.link_radius_px),
            rng=np.random.default_rng([int(cfg.seed), int(rows[i])]),
            clearance=clearance_map(free),
            relaxed_threshold=None if cfg.get("relaxed_threshold") is None else float(cfg.relaxed_threshold),
            feature_set=net.feature_set,
        )
        single[i] = result.connected and result.iterations == 1
        iterative[i] = result.connected
        inferences[i] = result.iterations
    timings["net_infer_s"] = time.perf_counter() - t0

    run = np.zeros(count, dtype=bool)
    run[chosen] = True
    by_family: dict[str, dict[str, Any]] = {}
    weighted = np.zeros(3)
    for code in sorted(set(families.tolist())):
        member = families == code
        entry: dict[str, Any] = {
            "n": int(member.sum()),
            **_point_and_coverage(pred[member], truth[member], covered[member], per_sample[member]),
        }
        sel = member & run
        if sel.any():
            rates = np.array([single[sel].mean(), iterative[sel].mean(), inferences[sel].mean()])
            weighted += rates * member.sum() / count
            entry.update(
                connectivity_samples=int(sel.sum()),
                connected_single=float(rates[0]),
                connected_iterative=float(rates[1]),
                mean_inferences=float(rates[2]),
            )
        by_family[FAMILY_NAMES[code]] = entry
    if chosen.size:
        metrics.update(
            connectivity_samples=int(chosen.size),
            connected_single=float(weighted[0]),
            connected_iterative=float(weighted[1]),
            mean_inferences=float(weighted[2]),
            net_infer_s_per_sample=timings["net_infer_s"] / chosen.size,
        )
    metrics["families"] = by_family
    timings["total_s"] = time.perf_counter() - t_split
    metrics["timings"] = timings

    keep = min(count, int(cfg.grid_samples))
    picture = {
        "split": split,
        "maps": np.stack([np.asarray(arrays["maps"][i]) for i in range(keep)]) if keep else np.zeros((0, 1, 1)),
        "points": small["points"][:keep],
        "labels": small["labels"][:keep],
        "probs": probs[:keep],
        "paths": [small["path"][i, : int(small["path_len"][i])] for i in range(keep)],
        "families": [FAMILY_NAMES[int(code)] for code in families[:keep]],
    }
    return metrics, picture


def draw_grid(picture: dict[str, Any], threshold: float, path: Path) -> None:
    """Save a PNG: per sample, the true region (left) and the predicted probability (right)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(picture["paths"])
    names = picture.get("families") or ["random"] * n
    fig, axes = plt.subplots(n, 2, figsize=(6.4, 3.2 * n), squeeze=False)
    for i in range(n):
        for j, (title, colour, cmap) in enumerate(
            (
                (f"true region ({names[i]})", picture["labels"][i], "coolwarm"),
                (f"predicted p (region: p >= {threshold:g})", picture["probs"][i], "viridis"),
            )
        ):
            ax = axes[i][j]
            ax.imshow(picture["maps"][i], cmap="gray", vmin=0, vmax=1, interpolation="nearest")
            pts = picture["points"][i]
            ax.scatter(pts[:, 0], pts[:, 1], c=colour, cmap=cmap, vmin=0, vmax=1, s=2, linewidths=0)
            if j == 1:
                region = picture["probs"][i] >= threshold
                ax.scatter(pts[region, 0], pts[region, 1], facecolors="none", edgecolors="orange", s=6, linewidths=0.3)
            p = picture["paths"][i]
            ax.plot(p[:, 0], p[:, 1], color="red", linewidth=0.8)
            ax.plot(*pts[0], "g^", markersize=5)
            ax.plot(*pts[1], "r*", markersize=7)
            ax.set_title(title, fontsize=8)
            ax.set_xticks([])
            ax.set_yticks([])
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _json_safe(value: Any) -> Any:
    """NaN -> None (strict JSON), numpy scalars -> Python numbers, recursively."""
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and math.isnan(value):
        return None
    return value


def _fmt(value: Any) -> str:
    return f"{value:.4f}" if isinstance(value, float) else str(value)


@dataclass(frozen=True)
class EvaluateSettings:
    """The scalar settings of ``conf/evaluate.yaml`` (errors name the key: ``batch_size must be >= 1``)."""

    grid_split: str = param("test", choices=SPLITS, doc="split drawn in regions.png")
    batch_size: int = param(64, 1, None, "clouds per network pass")
    max_iter: int = param(5, 1, None, "inferences of iterative re-inference")
    grid_samples: int = param(6, 0, None, "maps in regions.png")
    workers: int = param(0, 0, None, "processes of the feature + index pre-pass")
    max_samples: int | None = param(None, 1, None, "rows per split (null: all)", kind=int)
    connectivity_samples: int | None = param(200, 0, None, "netInfer samples per map family (null: all)", optional=True)
    threads: int | None = param(1, 1, None, "CPU threads of the network (null: the library's default)", optional=True)
    coverage_radius_px: float = param(10.0, above=0.0, doc="A* path coverage radius, px")
    link_radius_px: float = param(20.0, above=0.0, doc="BFS link radius, px")
    threshold: float | None = param(None, 0.0, 1.0, "region threshold (null: the file's)")

    def __post_init__(self) -> None:
        validate(self, "")


def _check_fields(cfg: DictConfig) -> EvaluateSettings:
    """Refuse bad values before any file is opened: the scalar ones are :func:`param` fields of
    :class:`EvaluateSettings`; each one-line message names its key."""
    check_config_keys(cfg, "evaluate")
    splits = cfg.splits
    if isinstance(splits, str) or not splits:
        raise ValueError(f"splits must name at least one split of {SPLITS}, e.g. splits=[test], got {splits!r}")
    for split in splits:
        if split not in SPLITS:
            raise ValueError(f"splits: each split must be one of {SPLITS}, got {split!r}")
    return settings_from_config(EvaluateSettings, OmegaConf.to_container(cfg, resolve=True))  # type: ignore[arg-type]


def evaluate(cfg: DictConfig) -> dict[str, Any]:
    """Evaluate ``cfg.checkpoint`` (``.pt`` or ``.onnx``) on ``cfg.splits`` and write the report folder.

    Returns:
        metrics.json's content.

    Raises:
        CheckpointError, DataError: unusable checkpoint/ONNX file or dataset (another cloud size, a
            dataset path that does not exist, requested splits that are all empty).
        ValueError: a bad config field (named; unknown fields too), ``dataset`` unset for an ONNX file.
    """
    _check_fields(cfg)
    if not cfg.dataset and Path(str(cfg.checkpoint)).suffix.lower() == ".onnx":
        raise ValueError(
            f"config field 'dataset' must be set: the ONNX file {cfg.checkpoint} records no dataset, e.g. dataset=data/dataset"
        )
    threads = torch.get_num_threads()
    try:
        if cfg.threads is not None:
            torch.set_num_threads(int(cfg.threads))
        return _evaluate(cfg)
    finally:
        torch.set_num_threads(threads)


def _evaluate(cfg: DictConfig) -> dict[str, Any]:
    """:func:`evaluate` after the config checks, with torch's thread count set."""
    t_start = time.perf_counter()
    net = load_net(cfg.checkpoint, str(cfg.device), None if cfg.threads is None else int(cfg.threads))
    if cfg.dataset:
        dataset = str(cfg.dataset)
    else:
        assert net.dataset is not None
        dataset = net.dataset
        if not Path(dataset).exists():
            raise DataError(f"the checkpoint's dataset {dataset} does not exist: give one with config field 'dataset'")
    threshold = float(net.threshold if cfg.threshold is None else cfg.threshold)
    out_dir = Path(cfg.out_dir) if cfg.out_dir else Path("reports") / time.strftime("%Y-%m-%d_%H-%M-%S")
    writable_dir(out_dir, "out_dir", keep=False)  # before the work, not after it
    ds = open_checked(dataset, net.num_points)
    try:
        sizes = {split: int(ds.indices(split).size) for split in SPLITS}
        todo = [split for split in cfg.splits if sizes[split] > 0]
        skipped = [split for split in cfg.splits if sizes[split] == 0]
        if not todo:
            raise DataError(
                f"config field 'splits' = {list(cfg.splits)}: dataset {dataset!r} has no samples in any of them "
                f"({', '.join(f'{s} {n}' for s, n in sizes.items())})"
            )
        for split in skipped:
            print(f"model.evaluate: note: dataset has no {split!r} samples; split skipped", flush=True)
        results: dict[str, Any] = {}
        picture = None
        for split in todo:
            results[split], pic = evaluate_split(net, ds, split, cfg, threshold)
            if split == cfg.grid_split or picture is None:
                picture = pic
        info = dataset_info(ds)
    finally:
        ds.close()
    notes = [f"split {split!r} skipped: the dataset has no {split} samples" for split in skipped]
    for key in ("map_size", "label_radius"):
        ours, theirs = net.trained_on.get(key), info.get(key)
        if ours is not None and theirs is not None and float(ours) != float(theirs):
            notes.append(f"the network was trained with {key} {ours:g}, the dataset has {theirs:g}")
    settings = OmegaConf.to_container(cfg, resolve=True)
    assert isinstance(settings, dict)
    settings["out_dir"] = str(out_dir)
    report = {
        "checkpoint": str(net.path.resolve()),
        "model_format": net.format,
        **net.info,
        "code_version": code_version(),
        "dataset": info,
        "evaluate_config": settings,
        "threshold": threshold,
        "skipped_splits": skipped,
        "notes": notes,
        "elapsed_s": time.perf_counter() - t_start,
        "splits": results,
    }
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "metrics.json").write_text(json.dumps(_json_safe(report), indent=2))
    drawn = picture is not None and len(picture["paths"]) > 0
    if drawn:
        assert picture is not None
        draw_grid(picture, threshold, out_dir / "regions.png")
    lines = _report_lines(report, cfg, picture["split"] if drawn and picture is not None else None)
    (out_dir / "report.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines), flush=True)
    print(f"model.evaluate: report in {out_dir} ({report['elapsed_s']:.0f} s)", flush=True)
    return report


def _report_lines(report: dict[str, Any], cfg: DictConfig, grid_split: str | None) -> list[str]:
    """report.md: what was evaluated, the per-split table, a per-family table per split."""
    results = report["splits"]
    if report["model_format"] == "onnx":
        epoch = report.get("checkpoint_epoch")
        what = (
            f"- ONNX model (run by the plugin's onnxruntime `OnnxRegionModel`): `{report['checkpoint']}` "
            f"(exported from epoch {epoch if epoch is not None else '?'}, trained at `{report.get('train_code_version')}`, "
            f"exported at `{report.get('export_code_version')}`)"
        )
    else:
        what = (
            f"- checkpoint: `{report['checkpoint']}` (epoch {report['checkpoint_epoch']}, "
            f"trained at `{report['train_code_version']}`)"
        )
    per_family = (
        "all samples" if cfg.connectivity_samples is None else f"up to {cfg.connectivity_samples} samples (the first)"
    )
    lines = [
        "# Region model evaluation",
        "",
        what,
        f"- dataset: `{report['dataset']['path']}` ({report['dataset']['num_samples']} samples, "
        f"{report['dataset']['map_size']} px maps, {report['dataset']['num_points']} points)",
        f"- code version: `{report['code_version']}`; threshold {report['threshold']:g}; coverage radius {cfg.coverage_radius_px} px; "
        f"BFS link radius {cfg.link_radius_px} px; up to {cfg.max_iter} inferences",
        f"- connectivity (netInfer): {per_family} of each map family per split; a split's figure weights each "
        f"family by its share of the split",
        f"- model: `{json.dumps(report['model_config'])}`",
        f"- evaluation time: {report['elapsed_s']:.1f} s",
    ]
    lines += [f"- note: {note}" for note in report["notes"]]
    lines += [
        "",
        "| metric | " + " | ".join(results) + " |",
        "|---|" + "---|" * len(results),
    ]
    for key in SPLIT_KEYS:
        lines.append(f"| {key} | " + " | ".join(_fmt(results[s].get(key, "-")) for s in results) + " |")
    for split, metrics in results.items():
        lines += [
            "",
            f"### Per map family: {split}",
            "",
            "| family | " + " | ".join(FAMILY_KEYS) + " |",
            "|---|" + "---|" * len(FAMILY_KEYS),
        ]
        for name, entry in metrics["families"].items():
            lines.append(f"| {name} | " + " | ".join(_fmt(entry.get(key, "-")) for key in FAMILY_KEYS) + " |")
    if grid_split is not None:
        lines += ["", f"![predicted vs true regions ({grid_split})](regions.png)"]
    return lines


@hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="evaluate")
def main(cfg: DictConfig) -> None:
    """``python -m model.evaluate checkpoint=...``; a user error is one line ``model.evaluate: error: ...``, exit 1."""
    run_stage("model.evaluate", evaluate, cfg, (ValueError,))


if __name__ == "__main__":
    main()
