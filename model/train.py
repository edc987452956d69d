"""Train the PointNet++ region model: ``python -m model.train`` (Hydra, ``conf/train.yaml``).

``train(cfg)`` is the whole stage; the ``@hydra.main`` entry point only calls it. It runs on one
CPU/GPU or under ``torchrun`` (DDP: gloo on CPU, nccl on GPU; every rank trains on its share of
the clouds). Every epoch rank 0 appends a line to ``<out_dir>/metrics.jsonl`` and writes
``last.pt`` atomically, and ``best.pt`` when the validation IoU of the region class improves.
``resume=true`` (or a checkpoint path) continues exactly where ``last.pt`` stopped: weights,
optimizer, schedule, epoch and RNG state (bit-for-bit on CPU with the same thread count).
An ``out_dir`` that holds an earlier run is refused before any work unless ``resume`` or
``overwrite=true`` says what to do with it.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import hydra
import numpy as np
import torch
import torch.distributed as dist
import torch.nn.functional as F
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from datagen.cli import CONF_DIR, check_config_keys, run_stage
from model.checkpoint import (
    CHECKPOINT_FORMAT,
    CHECKPOINT_VERSION,
    CheckpointError,
    checkpoint_json,
    code_version,
    config_difference,
    load_checkpoint,
    save_atomic,
)
from model.data import (
    CloudSet,
    DataError,
    augment_dihedral,
    cache_key,
    dataset_info,
    load_cloudset,
    open_checked,
    prepare_split,
    save_cloudset,
)
from model.pointnet2 import PointNet2Config, PointNet2Seg, count_parameters
from plugin.filelock import FileLock, LockHeldError
from plugin.guidance.features import FEATURE_SCHEMA_VERSION
from plugin.params import param, settings_from_config, validate

SPLITS = ("train", "val")
#: Files of a run in ``out_dir``; any of them there means an earlier run.
RUN_FILES = ("last.pt", "best.pt", "metrics.jsonl")
#: Held in ``out_dir`` while a run trains there: a second run on the same folder is refused.
LOCK_FILE = "train.lock"


class OutputExistsError(RuntimeError):
    """``out_dir`` holds an earlier run and the config says neither resume nor overwrite."""


@dataclass(frozen=True)
class Env:
    """Where this process runs: DDP rank/world and the torch device."""

    rank: int
    world: int
    local_rank: int
    device: torch.device

    @property
    def main(self) -> bool:
        """True on the rank that writes files and shows progress."""
        return self.rank == 0


def _setup_env(device: str) -> Env:
    world = int(os.environ.get("WORLD_SIZE", "1"))
    rank = int(os.environ.get("RANK", "0"))
    local_rank = int(os.environ.get("LOCAL_RANK", "0"))
    if device == "auto":
        device = "cuda" if torch.cuda.is_available() else "cpu"
    if device not in ("cpu", "cuda"):
        raise ValueError(f"device must be 'auto', 'cpu' or 'cuda', got {device!r}")
    if device == "cuda" and not torch.cuda.is_available():
        raise ValueError("device='cuda' but no CUDA device is available")
    dev = torch.device("cuda", local_rank) if device == "cuda" else torch.device("cpu")
    if device == "cuda":
        torch.cuda.set_device(dev)
    if world > 1 and not dist.is_initialized():
        dist.init_process_group(backend="nccl" if device == "cuda" else "gloo")
    return Env(rank=rank, world=world, local_rank=local_rank, device=dev)


@dataclass(frozen=True)
class TrainSettings:
    """The scalar top-level settings of ``conf/train.yaml`` (errors name the bare key: ``epochs must be >= 1``)."""

    epochs: int = param(150, 1, None, "training epochs")
    batch_size: int = param(64, 1, None, "clouds per optimizer step per process")
    threshold: float = param(0.5, above=0.0, below=1.0, doc="region probability threshold of the validation metrics")
    max_train_samples: int | None = param(None, 1, None, "use only the first n training clouds (null: all)", kind=int)
    max_val_samples: int | None = param(None, 1, None, "use only the first n validation clouds (null: all)", kind=int)
    patience: int | None = param(None, 1, None, "epochs without a val IoU rise before stopping (null: all)", kind=int)
    overwrite: bool = param(False, doc="replace an earlier run in out_dir")

    def __post_init__(self) -> None:
        validate(self, "")


@dataclass(frozen=True)
class OptimizerSettings:
    """``optimizer.*`` of ``conf/train.yaml``."""

    name: str = param("sgd", choices=("sgd", "adamw"), doc="optimizer")
    lr: float = param(0.001, above=0.0, doc="learning rate")
    momentum: float = param(0.0, 0.0, None, "SGD momentum", below=1.0)
    weight_decay: float = param(0.0, 0.0, None, "weight decay")

    def __post_init__(self) -> None:
        validate(self, "optimizer")


@dataclass(frozen=True)
class SchedulerSettings:
    """``scheduler.*`` of ``conf/train.yaml`` (``warmup_epochs < epochs`` is checked by :func:`_check_cfg`)."""

    name: str = param("constant", choices=("constant", "cosine", "step"), doc="learning-rate schedule")
    warmup_epochs: int = param(0, 0, None, "linear warm-up epochs")

    def __post_init__(self) -> None:
        validate(self, "scheduler")


def _check_cfg(cfg: DictConfig) -> TrainSettings:
    """Fail before any work on values that cannot train: each scalar setting is a :func:`param` field
    of :class:`TrainSettings`, :class:`OptimizerSettings` or :class:`SchedulerSettings`, and the
    one-line message names it by its key (``optimizer.lr must be > 0, got -1.0``)."""
    if cfg.dataset in (None, "", "???"):
        raise ValueError("dataset is required (path of a datagen output)")
    plain = _plain_cfg(cfg)
    settings = settings_from_config(TrainSettings, plain)
    settings_from_config(OptimizerSettings, plain["optimizer"])
    sch = settings_from_config(SchedulerSettings, plain["scheduler"])
    if not (sch.warmup_epochs == 0 or sch.warmup_epochs < settings.epochs):
        raise ValueError(f"scheduler.warmup_epochs must be in [0, epochs={settings.epochs}), got {sch.warmup_epochs}")
    weights = cfg.loss.class_weights
    if weights is not None and weights != "balanced":
        if len(weights) != 2 or any(float(w) <= 0 for w in weights):
            raise ValueError(f"loss.class_weights must be null, 'balanced' or two positive numbers, got {weights}")
    if settings.overwrite and cfg.resume not in (None, False, "false", ""):
        raise ValueError("config fields 'resume' and 'overwrite' exclude each other: continue the run or replace it")
    init = cfg.get("init")
    if init not in (None, "") and not Path(str(init)).is_file():
        raise ValueError(f"init = {init!r}: no such checkpoint file")
    return settings


def _refuse_earlier_run(cfg: DictConfig, out_dir: Path, resume_path: Path | None) -> None:
    """Raise :class:`OutputExistsError` when ``out_dir`` holds :data:`RUN_FILES` that this run
    would replace or truncate, i.e. neither ``resume`` nor ``overwrite=true`` is set."""
    if resume_path is not None or cfg.overwrite:
        return
    found = [name for name in RUN_FILES if (out_dir / name).exists()]
    if found:
        raise OutputExistsError(
            f"out_dir {out_dir} holds an earlier run ({', '.join(found)}): continue it with resume=true, "
            f"choose another out_dir, or replace it with overwrite=true"
        )


def lr_factor(step: int, total_steps: int, warmup_steps: int, cfg: DictConfig) -> float:
    """Learning-rate multiplier at optimizer step ``step`` (pure function, so resuming is exact)."""
    if warmup_steps > 0 and step < warmup_steps:
        return (step + 1) / warmup_steps
    if cfg.name == "constant":
        return 1.0
    if cfg.name == "step":
        return float(cfg.gamma) ** (step // max(1, int(cfg.step_size)))
    progress = (step - warmup_steps) / max(1, total_steps - warmup_steps)
    floor = float(cfg.min_lr_ratio)
    return floor + (1.0 - floor) * 0.5 * (1.0 + math.cos(math.pi * min(1.0, progress)))


def _class_weights(spec: Any, labels: np.ndarray, env: Env) -> torch.Tensor | None:
    if spec is None:
        return None
    if spec == "balanced":
        counts = torch.tensor([(labels == 0).sum(), (labels == 1).sum()], dtype=torch.float64)
        if env.world > 1:
            dist.all_reduce(counts)
        if (counts == 0).any():
            raise DataError("class_weights='balanced' needs both classes in the training split")
        weights = counts.sum() / (2.0 * counts)
    else:
        weights = torch.tensor([float(w) for w in spec], dtype=torch.float64)
    return weights.to(torch.float32).to(env.device)


def _load_splits(cfg: DictConfig, config: PointNet2Config, env: Env) -> tuple[dict[str, CloudSet], dict[str, Any], int]:
    """This rank's share of the train and val clouds, the dataset info and the per-rank step count."""
    ds = open_checked(cfg.dataset)
    try:
        info = dataset_info(ds)
        limits = {"train": cfg.get("max_train_samples"), "val": cfg.get("max_val_samples")}
        counts: dict[str, int] = {}
        for split in SPLITS:  # every check before any (minutes-long) pre-pass
            rows = ds.indices(split)
            if rows.size == 0:
                raise DataError(f"dataset {cfg.dataset!r} has no {split!r} split (0 samples)")
            counts[split] = int(rows.size if limits[split] is None else min(rows.size, limits[split]))
        if cfg.batch_size * env.world > counts["train"]:
            raise DataError(
                f"batch_size={cfg.batch_size} x {env.world} process(es) exceeds the {counts['train']} clouds of "
                f"the 'train' split"
            )
        sets: dict[str, CloudSet] = {}
        for split in SPLITS:
            count = counts[split]
            arrays = ds.load_split(split, in_memory=False)
            positions = np.arange(count)[env.rank :: env.world]
            small = {name: np.asarray(arrays[name]) for name in ("points", "labels", "start", "goal")}
            small = {name: value[:count] for name, value in small.items()}
            small["maps"] = arrays["maps"]
            key = cache_key(
                dataset={k: info[k] for k in ("path", "num_samples", "seed")},
                config=ds.config,
                levels=config.index_levels(),
                split=split,
                count=int(count),
                rank=env.rank,
                world=env.world,
                features=config.features,
            )
            cached = Path(cfg.cache_dir) / f"{split}-{key}-rank{env.rank}of{env.world}.npz" if cfg.cache_dir else None
            prepared = _read_cache(cached) if cached is not None else None
            if prepared is not None:
                sets[split] = prepared
            else:
                sets[split] = prepare_split(
                    small,
                    config.index_levels(),
                    positions=positions,
                    workers=int(cfg.workers),
                    desc=f"{split} features+indices",
                    progress=bool(cfg.progress) and env.main,
                    feature_set=config.features,
                )
                if cached is not None:
                    save_cloudset(sets[split], cached)
            info[f"used_{split}"] = int(count)
    finally:
        ds.close()
    steps = (info["used_train"] // env.world) // cfg.batch_size  # equal on every rank
    return sets, info, steps


def _read_cache(path: Path) -> CloudSet | None:
    """The prepared clouds cached at ``path``; None when there is no cache file yet, or when it is
    unreadable (truncated, corrupt): the cache is derived data, so it is then rebuilt, with a
    one-line notice naming the file."""
    if not path.is_file():
        return None
    try:
        return load_cloudset(path)
    except DataError as err:
        print(f"model.train: {err}; rebuilding it", file=sys.stderr, flush=True)
        return None


@torch.no_grad()
def evaluate_loss_confusion(
    model: torch.nn.Module,
    data: CloudSet,
    batch_size: int,
    threshold: float,
    device: torch.device,
    weights: torch.Tensor | None = None,
) -> tuple[float, np.ndarray, int]:
    """Summed NLL loss, ``[tn, fp, fn, tp]`` counts at ``threshold`` and the point count.

    Args:
        model: a :class:`PointNet2Seg` (or DDP wrapper); put in eval mode here.
        data: the clouds.
        batch_size: clouds per forward pass.
        threshold: region probability threshold.
        device: where to run.
        weights: optional class weights of the loss.
    """
    model.eval()
    loss_sum = 0.0
    confusion = np.zeros(4, dtype=np.int64)
    points = 0
    for lo in range(0, len(data), batch_size):
        feats, idx, labels = data.batch(np.arange(lo, min(lo + batch_size, len(data))), device)
        logp = model(feats, idx).float()
        loss_sum += float(F.nll_loss(logp.reshape(-1, 2), labels.reshape(-1), weight=weights, reduction="sum"))
        pred = logp[..., 1].exp() >= threshold
        truth = labels.bool()
        confusion += np.array(
            [
                int((~pred & ~truth).sum()),
                int((pred & ~truth).sum()),
                int((~pred & truth).sum()),
                int((pred & truth).sum()),
            ]
        )
        points += labels.numel()
    return loss_sum, confusion, points


def segmentation_metrics(confusion: np.ndarray) -> dict[str, float]:
    """Accuracy, precision, recall, F1, IoU of the region class and mean IoU from ``[tn, fp, fn, tp]``."""
    tn, fp, fn, tp = (float(c) for c in confusion)

    def ratio(a: float, b: float) -> float:
        return a / b if b > 0 else float("nan")

    iou1 = ratio(tp, tp + fp + fn)
    iou0 = ratio(tn, tn + fp + fn)
    precision, recall = ratio(tp, tp + fp), ratio(tp, tp + fn)
    return {
        "accuracy": ratio(tp + tn, tp + tn + fp + fn),
        "precision": precision,
        "recall": recall,
        "f1": ratio(2 * tp, 2 * tp + fp + fn),
        "iou": iou1,
        "mean_iou": (iou0 + iou1) / 2.0,
    }


def _resume_path(cfg: DictConfig, out_dir: Path) -> Path | None:
    resume = cfg.resume
    if resume in (None, False, "false", ""):
        return None
    path = out_dir / "last.pt" if resume in (True, "true") else Path(str(resume))
    if not path.is_file():
        raise CheckpointError(f"resume={resume!r}: checkpoint {path} does not exist")
    return path


def _truncate_metrics(path: Path, last_epoch: int) -> None:
    """Keep the metrics lines of epochs ``<= last_epoch`` (those after the resumed checkpoint are redone)."""
    if not path.is_file():
        return
    lines = path.read_bytes().split(b"\n")
    kept = []
    for lineno, raw in enumerate(lines, start=1):
        if not raw.strip():
            continue
        try:
            record = json.loads(raw.decode("utf-8"))
            epoch = int(record["epoch"])
        except (UnicodeDecodeError, json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
            if lineno == len(lines):  # the last line, without its newline: torn by an interrupted write
                continue
            raise CheckpointError(
                f"{path}:{lineno}: not a metrics record ({type(exc).__name__}); delete the line or train into a new out_dir"
            ) from None
        if epoch <= last_epoch:
            kept.append(raw.decode("utf-8"))
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text("".join(line + "\n" for line in kept))
    os.replace(tmp, path)


def _plain_cfg(cfg: DictConfig) -> dict[str, Any]:
    return OmegaConf.to_container(cfg, resolve=True)  # type: ignore[return-value]


def train(cfg: DictConfig) -> dict[str, Any]:
    """Train (or resume) per ``cfg`` (``conf/train.yaml``); returns the last epoch's metrics.

    Raises:
        ValueError: a bad config field (named; unknown fields too), :class:`model.data.DataError`
            for an unusable dataset/split/batch size, :class:`model.checkpoint.CheckpointError` for
            a resume checkpoint of another model config or dataset.
        OutputExistsError: ``out_dir`` holds an earlier run, without ``resume`` or ``overwrite``.
    """
    check_config_keys(cfg, "train")
    _check_cfg(cfg)
    config = PointNet2Config.from_dict(_plain_cfg(cfg.model))
    out_dir = Path(cfg.out_dir)
    made = not out_dir.exists()
    lock = _run_lock(out_dir)
    done = False
    try:
        result = _train_locked(cfg, config, out_dir)
        done = True
        return result
    finally:
        if lock is not None:
            lock.release()
        if made and not done and out_dir.is_dir() and not any(out_dir.iterdir()):
            out_dir.rmdir()  # refused before any work: leave nothing behind


def _run_lock(out_dir: Path) -> FileLock | None:
    """Take the lock of one training run on ``out_dir``; None on ranks other than 0 (the ranks of
    one DDP run share rank 0's lock).

    Raises:
        OutputExistsError: another ``model.train`` process holds it (its pid named), or ``out_dir``
            cannot be made (a file is in the way, no permission).
    """
    if int(os.environ.get("RANK", "0")) != 0:
        return None
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        return FileLock(out_dir / LOCK_FILE).acquire()
    except LockHeldError as err:
        raise OutputExistsError(
            f"out_dir {out_dir} is in use: another model.train run ({err.holder}) is training there; "
            "wait for it to finish or choose another out_dir"
        ) from None
    except OSError as err:
        raise OutputExistsError(f"out_dir {out_dir}: {err.strerror or err}") from None


def _train_locked(cfg: DictConfig, config: PointNet2Config, out_dir: Path) -> dict[str, Any]:
    resume_path = _resume_path(cfg, out_dir)
    _refuse_earlier_run(cfg, out_dir, resume_path)
    resume_ckpt = load_checkpoint(resume_path) if resume_path is not None else None
    if resume_ckpt is not None:
        diff = config_difference(checkpoint_json(resume_ckpt, "model_config"), config.to_dict())
        if diff:
            raise CheckpointError(f"resume checkpoint {resume_path} has another model config: {', '.join(diff)}")
    init_ckpt = None
    if resume_ckpt is None and cfg.get("init") not in (None, ""):
        init_ckpt = load_checkpoint(Path(str(cfg.init)))
        diff = config_difference(checkpoint_json(init_ckpt, "model_config"), config.to_dict())
        if diff:
            raise CheckpointError(f"init checkpoint {cfg.init} has another model config: {', '.join(diff)}")

    if cfg.threads:
        torch.set_num_threads(int(cfg.threads))
    env = _setup_env(str(cfg.device))
    try:
        return _train(cfg, config, out_dir, resume_path, resume_ckpt, env, init_ckpt)
    finally:
        if env.world > 1 and dist.is_initialized():
            dist.destroy_process_group()


def _train(
    cfg: DictConfig,
    config: PointNet2Config,
    out_dir: Path,
    resume_path: Path | None,
    resume_ckpt: dict[str, Any] | None,
    env: Env,
    init_ckpt: dict[str, Any] | None = None,
) -> dict[str, Any]:
    if env.device.type == "cpu":
        torch.use_deterministic_algorithms(True)
    sets, info, steps_per_epoch = _load_splits(cfg, config, env)
    if resume_ckpt is not None:
        old = checkpoint_json(resume_ckpt, "dataset")
        for key in ("num_samples", "num_points", "map_size", "seed", "used_train", "used_val"):
            if old.get(key) != info.get(key):
                raise CheckpointError(
                    f"resume checkpoint {resume_path} was trained on another dataset: {key} {old.get(key)!r} vs {info.get(key)!r}"
                )

    torch.manual_seed(int(cfg.seed))
    model = PointNet2Seg(config).to(env.device)
    if init_ckpt is not None:  # fine-tuning: weights only; optimizer, schedule and epochs start anew
        model.load_state_dict(init_ckpt["model"])
    net: torch.nn.Module = model
    if env.world > 1:
        net = torch.nn.parallel.DistributedDataParallel(
            model, device_ids=[env.device.index] if env.device.type == "cuda" else None
        )
    opt_cfg = cfg.optimizer
    if opt_cfg.name == "sgd":
        optimizer: torch.optim.Optimizer = torch.optim.SGD(
            model.parameters(),
            lr=opt_cfg.lr,
            momentum=opt_cfg.momentum,
            weight_decay=opt_cfg.weight_decay,
            nesterov=bool(opt_cfg.nesterov) and opt_cfg.momentum > 0,
        )
    else:
        optimizer = torch.optim.AdamW(model.parameters(), lr=opt_cfg.lr, weight_decay=opt_cfg.weight_decay)
    total_steps = int(cfg.epochs) * steps_per_epoch
    warmup = int(cfg.scheduler.warmup_epochs) * steps_per_epoch
    scheduler = torch.optim.lr_scheduler.LambdaLR(
        optimizer, lambda step: lr_factor(step, total_steps, warmup, cfg.scheduler)
    )
    use_amp = env.device.type == "cuda" and bool(cfg.amp)
    amp_dtype = torch.bfloat16 if use_amp and torch.cuda.is_bf16_supported() else torch.float16
    scaler = torch.amp.GradScaler("cuda", enabled=use_amp and amp_dtype == torch.float16)
    weights = _class_weights(cfg.loss.class_weights, sets["train"].labels, env)

    start_epoch, best_iou, best_metrics = 0, -1.0, {}
    if resume_ckpt is not None:
        model.load_state_dict(resume_ckpt["model"])
        optimizer.load_state_dict(resume_ckpt["optimizer"])
        scheduler.load_state_dict(resume_ckpt["scheduler"])
        scaler.load_state_dict(resume_ckpt["scaler"])
        start_epoch, best_iou = int(resume_ckpt["epoch"]), float(resume_ckpt["best_iou"])
        best_metrics = checkpoint_json(resume_ckpt, "best_metrics")
    # per-rank stream for dropout; restored exactly on resume
    torch.manual_seed(int(cfg.seed) * 1000 + env.rank + 1)
    if resume_ckpt is not None:
        torch.set_rng_state(
            resume_ckpt["rng_torch"][env.rank] if resume_ckpt["rng_torch"].dim() > 1 else resume_ckpt["rng_torch"]
        )
        if env.device.type == "cuda" and resume_ckpt.get("rng_cuda") is not None:
            torch.cuda.set_rng_state(resume_ckpt["rng_cuda"])

    if env.main:
        out_dir.mkdir(parents=True, exist_ok=True)
        if resume_ckpt is None:  # a new run (overwrite=true replaces all of an earlier one)
            for name in RUN_FILES:
                (out_dir / name).unlink(missing_ok=True)
        else:
            _truncate_metrics(out_dir / "metrics.jsonl", start_epoch)
        (out_dir / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
        print(
            f"training {count_parameters(model)} parameters on {env.device} x{env.world}, "
            f"{info['used_train']} train / {info['used_val']} val clouds, {steps_per_epoch} steps/epoch, "
            f"epochs {start_epoch + 1}..{cfg.epochs} -> {out_dir}",
            flush=True,
        )
    train_set, val_set = sets["train"], sets["val"]
    record: dict[str, Any] = checkpoint_json(resume_ckpt, "metrics") if resume_ckpt is not None else {}
    patience = cfg.get("patience")
    for epoch in range(start_epoch + 1, int(cfg.epochs) + 1):
        best_epoch = int(best_metrics.get("epoch", 0)) if best_metrics else 0
        if patience is not None and best_epoch and epoch - 1 - best_epoch >= int(patience):
            if env.main:
                print(
                    f"stopping after epoch {epoch - 1}: val_iou has not risen for {patience} epochs (best {best_iou:.4f} at epoch {best_epoch})",
                    flush=True,
                )
            break
        net.train()
        order = np.random.default_rng([int(cfg.seed), epoch, env.rank]).permutation(len(train_set))
        aug = torch.Generator().manual_seed(int(cfg.seed) * 1_000_003 + epoch * 101 + env.rank)
        loss_sum, seen = torch.zeros((), dtype=torch.float64), 0
        t0 = time.perf_counter()
        bar = tqdm(
            range(steps_per_epoch),
            desc=f"epoch {epoch}/{cfg.epochs}",
            disable=not (cfg.progress and env.main),
            unit="batch",
            leave=False,
        )
        for step in bar:
            select = order[step * cfg.batch_size : (step + 1) * cfg.batch_size]
            feats, idx, labels = train_set.batch(select, env.device)
            if cfg.augment:
                feats = augment_dihedral(feats, aug)
            with torch.autocast(device_type=env.device.type, dtype=amp_dtype, enabled=use_amp):
                logp = net(feats, idx)
            loss = F.nll_loss(logp.float().reshape(-1, 2), labels.reshape(-1), weight=weights)
            optimizer.zero_grad(set_to_none=True)
            scaler.scale(loss).backward()
            scaler.step(optimizer)
            scaler.update()
            scheduler.step()
            loss_sum += loss.detach().double().cpu()
            seen += len(select)
            bar.set_postfix(loss=f"{loss.item():.4f}", clouds_s=f"{seen * env.world / (time.perf_counter() - t0):.1f}")
        train_time = time.perf_counter() - t0
        val_loss, confusion, val_points = evaluate_loss_confusion(
            net, val_set, cfg.batch_size, cfg.threshold, env.device, weights
        )
        totals = torch.tensor(
            [float(loss_sum), float(steps_per_epoch), val_loss, float(val_points), *confusion.tolist()],
            dtype=torch.float64,
        )
        if env.world > 1:
            dist.all_reduce(totals)
        metrics = segmentation_metrics(totals[4:].numpy())
        record = {
            "epoch": epoch,
            "train_loss": float(totals[0] / max(1.0, float(totals[1]))),
            "val_loss": float(totals[2] / max(1.0, float(totals[3]))),
            "val_iou": metrics["iou"],
            "val_mean_iou": metrics["mean_iou"],
            "val_accuracy": metrics["accuracy"],
            "val_precision": metrics["precision"],
            "val_recall": metrics["recall"],
            "val_f1": metrics["f1"],
            "lr": float(optimizer.param_groups[0]["lr"]),
            "clouds_per_s": seen * env.world / train_time,
            "epoch_time_s": time.perf_counter() - t0,
            "world_size": env.world,
        }
        record = {key: (None if isinstance(v, float) and math.isnan(v) else v) for key, v in record.items()}
        improved = not math.isnan(metrics["iou"]) and metrics["iou"] > best_iou
        if improved:
            best_iou, best_metrics = metrics["iou"], record
        rng_states = [torch.get_rng_state()]
        if env.world > 1:
            gathered = [torch.empty_like(rng_states[0]) for _ in range(env.world)]
            dist.all_gather_object(gathered, rng_states[0])
            rng_states = gathered
        if env.main:
            payload = {
                "format": CHECKPOINT_FORMAT,
                "version": CHECKPOINT_VERSION,
                "model": model.state_dict(),
                "model_config": json.dumps(config.to_dict()),
                "feature_schema_version": FEATURE_SCHEMA_VERSION,
                "train_config": json.dumps(_plain_cfg(cfg)),
                "dataset": json.dumps(info),
                "metrics": json.dumps(record),
                "best_metrics": json.dumps(best_metrics),
                "epoch": epoch,
                "best_iou": best_iou,
                "threshold": float(cfg.threshold),
                "code_version": code_version(),
                "optimizer": optimizer.state_dict(),
                "scheduler": scheduler.state_dict(),
                "scaler": scaler.state_dict(),
                "rng_torch": torch.stack(rng_states) if env.world > 1 else rng_states[0],
                "rng_cuda": torch.cuda.get_rng_state() if env.device.type == "cuda" else None,
            }
            # metrics line first: a crash in between leaves a line that resume drops and redoes
            with open(out_dir / "metrics.jsonl", "a") as handle:
                handle.write(json.dumps(record) + "\n")
            if improved:
                save_atomic(payload, out_dir / "best.pt")
            save_atomic(payload, out_dir / "last.pt")
            print(
                f"epoch {epoch}: train_loss {record['train_loss']:.4f} val_loss {record['val_loss']:.4f} "
                f"val_iou {record['val_iou']:.4f} ({record['clouds_per_s']:.1f} clouds/s)",
                flush=True,
            )
        if env.world > 1:
            dist.barrier()
    return record


@hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="train")
def main(cfg: DictConfig) -> None:
    """``python -m model.train [key=value ...]``; a user error is one line ``model.train: error: ...``, exit 1."""
    run_stage("model.train", train, cfg, (ValueError, OutputExistsError))


if __name__ == "__main__":
    main()
