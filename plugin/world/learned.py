"""A walker predictor learned from recorded pedestrians (numpy only; docs/prediction.md).

The model maps a person's recent past, in the person's own frame, to their displacement at fixed
horizons (``horizons``, s: 0.4, 0.8, ... 4.8 s for the shipped file):

* **Input times.** The person's track is resampled by linear interpolation at ``now_i - k step``
  (``step`` 0.4 s, ``k = 0 .. L``; ``now_i`` the last sighting), with ``L`` the most steps the
  track covers, at most ``past_steps`` (8: 3.2 s). There is one model per ``L`` in
  ``min_steps .. past_steps``; a person whose track covers less than ``min_steps`` steps is
  predicted by constant velocity (the caller's fallback).
* **Frame.** Rotated so that the displacement over the last ``min(L, 2)`` steps points along +x
  (the world frame when that displacement is under 1 mm).
* **Features** (:func:`walker_features`): the ``L`` past displacements ``(2 L)``, m per step; with
  ``neighbours = K > 0`` also, for the K nearest other people within ``neighbour_range``
  (nearest first), ``e * [ux, uy, rvx, rvy, 1]`` where ``u`` is the unit vector to them, ``rv``
  their velocity relative to the person's (m/s, last step), and ``e = exp(-d / 2 m)`` (all zero
  for a missing neighbour).
* **Output** (:meth:`WalkerModel.displacements`): ``(H, 2)`` metres from the last sighting, in
  the person's frame, rotated back to the world; a linear map of the standardised features plus,
  optionally, a one-hidden-layer tanh network on the same features.

Training (``python -m studies.walker_model``) builds its inputs with the same :func:`walker_features`.
:func:`predict_tracks` is what :class:`plugin.world.crowd.CrowdTracker` calls for ``model: learned``.
The file is a ``.npz`` of float64 arrays plus a JSON ``info`` string (format, training data and
validation figures); :data:`FORMAT` names the layout.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

#: Layout tag stored in (and required of) a weights file.
FORMAT = "namr-walker-1"
#: The shipped weights (package data).
SHIPPED_WEIGHTS: Path = Path(__file__).resolve().parents[1] / "models" / "walker_model.npz"
#: Length scale of the neighbour weight ``exp(-d / NEIGHBOUR_SCALE_M)``, m.
NEIGHBOUR_SCALE_M = 2.0
#: Features per neighbour.
NEIGHBOUR_FEATURES = 5


@dataclass(frozen=True)
class _Head:
    """One model (one past length): standardisation, linear map and optional hidden layer."""

    mu: np.ndarray  # (F,)
    sd: np.ndarray  # (F,)
    linear: np.ndarray  # (F + 1, 2H): last row is the bias
    hidden: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None  # W1 (F, U), b1 (U,), W2 (U, 2H), b2 (2H,)

    def __call__(self, feats: np.ndarray) -> np.ndarray:
        """``(N, 2H)`` outputs for ``(N, F)`` features."""
        x = (feats - self.mu) / self.sd
        out = x @ self.linear[:-1] + self.linear[-1]
        if self.hidden is not None:
            w1, b1, w2, b2 = self.hidden
            out = out + np.tanh(x @ w1 + b1) @ w2 + b2
        return out


@dataclass(frozen=True)
class WalkerModel:
    """A loaded walker model (:func:`load_walker_model`).

    Attributes:
        step: time between input samples, s.
        past_steps: most past steps used (``L`` max).
        min_steps: fewest past steps a model exists for.
        horizons: ``(H,)`` look-aheads of the outputs, s, ``step, 2 step, ...``.
        neighbours: nearest neighbours in the features (0: none).
        neighbour_range: neighbours farther than this are ignored, m.
        info: the file's JSON facts (training data, split, validation errors).
    """

    step: float
    past_steps: int
    min_steps: int
    horizons: np.ndarray
    neighbours: int
    neighbour_range: float
    heads: dict[int, _Head] = field(repr=False)
    info: dict[str, Any] = field(default_factory=dict, repr=False)

    @property
    def past_span(self) -> float:
        """Seconds of past the longest model reads."""
        return self.past_steps * self.step

    def n_features(self, steps: int) -> int:
        """Feature count of the model for ``steps`` past steps."""
        return 2 * steps + NEIGHBOUR_FEATURES * self.neighbours

    def displacements(self, feats: np.ndarray, steps: int) -> np.ndarray:
        """``(N, H, 2)`` metres, person frame: displacement at each horizon for ``(N, F)`` features
        (:func:`walker_features`) of people with ``steps`` past steps."""
        out = self.heads[steps](np.asarray(feats, dtype=np.float64))
        return out.reshape(-1, self.horizons.size, 2)


def load_walker_model(path: str | Path = SHIPPED_WEIGHTS) -> WalkerModel:
    """Read a weights file written by ``studies.walker_model`` (:data:`FORMAT`).

    Raises:
        FileNotFoundError: no such file.
        ValueError: not a walker-model file, or inconsistent shapes (one line).
    """
    file = Path(path)
    if not file.is_file():
        raise FileNotFoundError(f"walker model not found: {file}")
    with np.load(file, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    try:
        info = json.loads(str(arrays["info"]))
        if info.get("format") != FORMAT:
            raise ValueError(f"format {info.get('format')!r}, expected {FORMAT!r}")
        step, past, low = float(info["step"]), int(info["past_steps"]), int(info["min_steps"])
        k, rng = int(info["neighbours"]), float(info["neighbour_range"])
        horizons = np.asarray(arrays["horizons"], dtype=np.float64).reshape(-1)
        if not np.allclose(horizons, step * np.arange(1, horizons.size + 1)) or horizons.size < 2:
            raise ValueError("horizons must be step, 2 step, ... (at least two)")
        heads: dict[int, _Head] = {}
        for n in range(low, past + 1):
            f = 2 * n + NEIGHBOUR_FEATURES * k
            lin = arrays[f"linear_{n}"]
            mu, sd = arrays[f"mu_{n}"], arrays[f"sd_{n}"]
            if lin.shape != (f + 1, 2 * horizons.size) or mu.shape != (f,) or sd.shape != (f,) or (sd <= 0).any():
                raise ValueError(f"model for {n} steps: bad shapes {lin.shape}, {mu.shape}, {sd.shape}")
            hidden = None
            if f"w1_{n}" in arrays:
                hidden = (arrays[f"w1_{n}"], arrays[f"b1_{n}"], arrays[f"w2_{n}"], arrays[f"b2_{n}"])
                if hidden[0].shape[0] != f or hidden[2].shape[1] != 2 * horizons.size:
                    raise ValueError(f"model for {n} steps: bad hidden-layer shapes")
            heads[n] = _Head(mu, sd, lin, hidden)
    except (KeyError, TypeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{file}: not a walker-model file ({exc!r})") from None
    except ValueError as exc:
        raise ValueError(f"{file}: {exc}") from None
    return WalkerModel(step, past, low, horizons, k, rng, heads, info)


def resample_tracks(tracks: list[np.ndarray], step: float, steps: int) -> np.ndarray:
    """``(M, steps + 1, 2)`` metres: each track ``(n_i, 3)`` ``[t, x, y]`` (times ascending)
    linearly interpolated at ``t_last - k step``, oldest first (``k = steps .. 0``); times before a
    track's first are clamped to it."""
    m = len(tracks)
    sizes = np.array([tr.shape[0] for tr in tracks], dtype=np.int64)
    width = int(sizes.max()) if m else 1
    t = np.full((m, width), np.inf)
    xy = np.empty((m, width, 2))
    for i, tr in enumerate(tracks):
        t[i, : tr.shape[0]] = tr[:, 0]
        xy[i, : tr.shape[0]] = tr[:, 1:]
        xy[i, tr.shape[0] :] = tr[-1, 1:]
    rows = np.arange(m)[:, None]
    last = t[np.arange(m), sizes - 1]
    q = np.maximum(last[:, None] - step * np.arange(steps, -1, -1, dtype=np.float64), t[:, :1])  # (M, K)
    j = (t[:, None, :] <= q[:, :, None]).sum(axis=2) - 1  # last knot at or before each query
    j = np.clip(j, 0, np.maximum(sizes - 2, 0)[:, None])
    k = np.minimum(j + 1, (sizes - 1)[:, None])
    t0, t1 = t[rows, j], t[rows, k]
    gap = t1 - t0
    frac = np.clip(np.divide(q - t0, gap, out=np.zeros_like(q), where=gap > 0), 0.0, 1.0)
    return xy[rows, j] + frac[..., None] * (xy[rows, k] - xy[rows, j])


def person_frames(past: np.ndarray) -> np.ndarray:
    """``(N, 2, 2)`` rotations world -> person frame for ``past`` ``(N, L + 1, 2)`` positions
    (oldest first): the displacement over the last ``min(L, 2)`` steps becomes +x."""
    back = min(past.shape[1] - 1, 2)
    d = past[:, -1] - past[:, -1 - back]
    norm = np.hypot(d[:, 0], d[:, 1])
    ok = norm > 1e-3
    c = np.where(ok, d[:, 0] / np.where(ok, norm, 1.0), 1.0)
    s = np.where(ok, d[:, 1] / np.where(ok, norm, 1.0), 0.0)
    return np.stack([np.stack([c, s], axis=1), np.stack([-s, c], axis=1)], axis=1)


def walker_features(
    past: np.ndarray,
    frames: np.ndarray,
    others_xy: np.ndarray | None = None,
    others_v: np.ndarray | None = None,
    self_index: np.ndarray | None = None,
    neighbours: int = 0,
    neighbour_range: float = 6.0,
    step: float = 0.4,
) -> np.ndarray:
    """``(N, 2L + 5K)`` features of ``N`` people (module docstring).

    Args:
        past: ``(N, L + 1, 2)`` metres, each person's resampled past, oldest first.
        frames: ``(N, 2, 2)`` rotations world -> person frame (:func:`person_frames`).
        others_xy: ``(P, 2)`` metres, everyone's position now (for neighbours).
        others_v: ``(P, 2)`` m/s, everyone's velocity (last step).
        self_index: ``(N,)`` int, each person's row in ``others_xy`` (left out of their neighbours;
            -1 when absent).
        neighbours: ``K``; 0 gives the past displacements only.
        neighbour_range: m.
        step: s per past step (for the person's own velocity).
    """
    n = past.shape[0]
    disp = np.diff(past, axis=1)  # (N, L, 2) world
    local = np.einsum("nij,nlj->nli", frames, disp).reshape(n, -1)
    if neighbours <= 0:
        return local
    assert others_xy is not None and others_v is not None and self_index is not None
    out = np.zeros((n, NEIGHBOUR_FEATURES * neighbours))
    if others_xy.shape[0] == 0 or n == 0:
        return np.concatenate([local, out], axis=1)
    rel = others_xy[None, :, :] - past[:, -1][:, None, :]  # (N, P, 2)
    dist = np.hypot(rel[..., 0], rel[..., 1])
    rows = np.arange(n)
    mine = self_index >= 0
    dist[rows[mine], self_index[mine]] = np.inf
    dist[dist > neighbour_range] = np.inf
    k = min(neighbours, others_xy.shape[0])
    order = np.argsort(dist, axis=1, kind="stable")[:, :k]  # (N, k)
    d = np.take_along_axis(dist, order, axis=1)
    present = np.isfinite(d)
    r = rel[rows[:, None], order]  # (N, k, 2)
    v_self = disp[:, -1] / step
    rv = others_v[order] - v_self[:, None, :]
    dd = np.where(present, d, 1.0)
    u = r / np.maximum(dd, 1e-6)[..., None]
    e = np.where(present, np.exp(-dd / NEIGHBOUR_SCALE_M), 0.0)
    ul = np.einsum("nij,nkj->nki", frames, u)
    rvl = np.einsum("nij,nkj->nki", frames, rv)
    block = np.concatenate([ul, rvl, np.ones((n, k, 1))], axis=2) * e[..., None]  # (N, k, 5)
    out[:, : NEIGHBOUR_FEATURES * k] = block.reshape(n, -1)
    return np.concatenate([local, out], axis=1)


def interpolate_horizons(disp: np.ndarray, horizons: np.ndarray, ahead: np.ndarray) -> np.ndarray:
    """``(N, T, 2)`` displacement at look-aheads ``ahead`` ``(N, T)`` s >= 0, linear between the
    model's ``(N, H, 2)`` displacements at the uniform ``horizons`` ``(H,)`` (zero at 0 s) and
    extrapolated beyond the last one with the velocity of its last interval."""
    step = float(horizons[0])
    n, h = disp.shape[0], horizons.size
    knots = np.concatenate([np.zeros((n, 1, 2)), disp], axis=1)  # (N, H + 1, 2)
    pos = ahead / step
    j = np.minimum(np.floor(pos).astype(np.int64), h - 1)  # segment index, last one extended
    frac = (pos - j)[..., None]
    rows = np.arange(n)[:, None]
    return knots[rows, j] + frac * (knots[rows, j + 1] - knots[rows, j])


def predict_tracks(model: WalkerModel, tracks: list[np.ndarray], ahead: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Predicted positions of tracked people.

    Args:
        model: the walker model.
        tracks: M arrays ``(n_i, 3)`` ``[t_s, x_m, y_m]``, oldest first (the tracker's history).
        ahead: ``(M, T)`` seconds of look-ahead from each person's last sighting, >= 0.

    Returns:
        ``means (M, T, 2)`` metres (rows for the people the model does not cover are NaN) and
        ``covered (M,)`` bool: the people whose track spans at least ``min_steps`` steps (the
        others are left to the caller's fallback).
    """
    m = len(tracks)
    means = np.full((m, ahead.shape[1] if ahead.ndim == 2 else 0, 2), np.nan)
    covered = np.zeros(m, dtype=bool)
    if m == 0:
        return means, covered
    eps = 1e-6
    steps = np.array([min(model.past_steps, int((tr[-1, 0] - tr[0, 0]) / model.step + eps)) for tr in tracks])
    full = resample_tracks(tracks, model.step, model.past_steps)  # (M, past_steps + 1, 2)
    last = full[:, -1]
    v_last = np.where((steps >= 1)[:, None], (full[:, -1] - full[:, -2]) / model.step, 0.0)
    for n in np.unique(steps):
        if n < model.min_steps:
            continue
        idx = np.flatnonzero(steps == n)
        past = full[idx, model.past_steps - n :]
        frames = person_frames(past)
        feats = walker_features(past, frames, last, v_last, idx, model.neighbours, model.neighbour_range, model.step)
        local = model.displacements(feats, int(n))  # (N, H, 2) person frame
        world = np.einsum("nji,nhj->nhi", frames, local)  # frames.T @ local
        means[idx] = last[idx, None, :] + interpolate_horizons(world, model.horizons, ahead[idx])
        covered[idx] = True
    return means, covered


__all__ = [
    "FORMAT",
    "SHIPPED_WEIGHTS",
    "WalkerModel",
    "interpolate_horizons",
    "load_walker_model",
    "person_frames",
    "predict_tracks",
    "resample_tracks",
    "walker_features",
]
