"""Replayed pedestrian trajectories: piecewise-linear tracks and the ETH/UCY file loader.

:class:`TrajectoryCrowd` is the crowd the simulator replays (``positions(t) -> (M, 3)
[id, x_m, y_m]``, see ``bench.sim.CrowdSource``); both the built-in synthetic crowds
(:mod:`bench.crowds`) and recorded data sets (:func:`load_eth_ucy`) produce one.

ETH/UCY processed format: one observation per line, ``frame id x y`` separated by tabs or spaces,
metres, sorted by frame; frame ids step 10 per 0.4 s (``SECONDS_PER_FRAME = 0.04``).

:class:`RecordedCrowd` (:func:`recorded_crowd`) is how a benchmark replays a file: each run starts
at its own time offset into the recording (``run * run_offset_s``, modulo the recording's period)
and, with ``loop``, the recording repeats end to start; every person is present only during their
own recorded span, so nobody is carried or interpolated across the loop's seam (the people of the
recording's end vanish where their tracks end, those of its start appear where theirs start), and
each repetition has its own ids. Recorded people appear and vanish where the recording starts and ends
their tracks, which can be right next to the robot: :meth:`TrajectoryCrowd.appearances` lists
those events and :meth:`TrajectoryCrowd.appears_near` counts the ones near the robot.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from bench.detours import Detours

if TYPE_CHECKING:
    from plugin.world.occupancy import OccupancyMap

#: Seconds per frame id in the ETH/UCY processed files (ids step 10 = 0.4 s).
SECONDS_PER_FRAME = 0.04
#: Largest accepted |coordinate| of a recorded person, m, in the file and after scaling: beyond it is a
#: unit or format mistake (and 1e308 overflows the interpolation).
MAX_COORDINATE_M = 1e6


class TrajectoryCrowd:
    """Pedestrians moving along piecewise-linear tracks; each is present from its first to its last knot.

    Args:
        ids: ``(M,)`` distinct integer ids.
        tracks: M pairs ``(times (K_i,) s, xy (K_i, 2) m)``, times non-decreasing, ``K_i >= 1``.
            A repeated time with the same position is a pause; positions between knots are linear.

    Raises:
        ValueError: mismatched lengths, repeated ids, empty or non-finite tracks, decreasing times.
    """

    def __init__(
        self,
        ids: Sequence[int] | np.ndarray,
        tracks: Sequence[tuple[np.ndarray, np.ndarray]],
    ) -> None:
        id_arr = np.asarray(ids, dtype=np.int64).reshape(-1)
        if id_arr.size != len(tracks):
            raise ValueError(f"ids has {id_arr.size} entries but tracks has {len(tracks)}")
        if np.unique(id_arr).size != id_arr.size:
            raise ValueError("ids must be distinct")
        times, points, first, last = [], [], [], []
        for pid, (t, xy) in zip(id_arr, tracks):
            t = np.asarray(t, dtype=np.float64).reshape(-1)
            xy = np.asarray(xy, dtype=np.float64)
            if t.size == 0 or xy.shape != (t.size, 2):
                raise ValueError(
                    f"track of id {pid}: need times (K,) and xy (K, 2) with K >= 1, got {t.shape}, {xy.shape}"
                )
            if not (np.isfinite(t).all() and np.isfinite(xy).all()):
                raise ValueError(f"track of id {pid} has non-finite values")
            if (np.diff(t) < 0).any():
                raise ValueError(f"track of id {pid}: times must be non-decreasing")
            times.append(t)
            points.append(xy)
            first.append(t[0])
            last.append(t[-1])
        self._ids = id_arr
        self._first = np.array(first, dtype=np.float64)
        self._last = np.array(last, dtype=np.float64)
        counts = np.array([t.size for t in times], dtype=np.int64)
        self._start = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)[: counts.size]
        self._end = self._start + counts - 1  # index of each track's last knot
        self._t = np.concatenate(times) if times else np.zeros(0)
        self._xy = np.concatenate(points) if points else np.zeros((0, 2))
        # one sorted key per knot: track index * span + time, so one searchsorted serves all tracks
        self._t0 = float(self._first.min()) if counts.size else 0.0
        self._span = (float(self._last.max()) - self._t0 + 1.0) if counts.size else 1.0
        track_of_knot = np.repeat(np.arange(counts.size), counts)
        self._key = track_of_knot * self._span + (self._t - self._t0)

    @property
    def ids(self) -> np.ndarray:
        """``(M,)`` int64 ids."""
        return self._ids.copy()

    @property
    def time_span(self) -> tuple[float, float]:
        """``(first, last)`` seconds at which anyone is present (``(0, 0)`` when empty)."""
        if self._ids.size == 0:
            return 0.0, 0.0
        return float(self._first.min()), float(self._last.max())

    def __len__(self) -> int:
        return int(self._ids.size)

    def tracks(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """The knots ``(times (K_i,), xy (K_i, 2))`` of every pedestrian, in ``ids`` order (copies)."""
        return [(self._t[s : e + 1].copy(), self._xy[s : e + 1].copy()) for s, e in zip(self._start, self._end)]

    def positions_at(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Everyone's position at many times.

        Args:
            times: ``(T,)`` seconds.

        Returns:
            ``xy (M, T, 2)`` metres (clamped to the track's ends outside its span) and
            ``present (M, T)`` bool (``first <= t <= last``).
        """
        ts = np.asarray(times, dtype=np.float64).reshape(-1)
        m = self._ids.size
        if m == 0:
            return np.zeros((0, ts.size, 2)), np.zeros((0, ts.size), dtype=bool)
        present = (ts[None, :] >= self._first[:, None]) & (ts[None, :] <= self._last[:, None])
        tc = np.clip(ts[None, :], self._first[:, None], self._last[:, None])  # (M, T)
        key = np.arange(m)[:, None] * self._span + (tc - self._t0)
        j = np.searchsorted(self._key, key, side="right") - 1
        j = np.clip(j, self._start[:, None], np.maximum(self._end[:, None] - 1, self._start[:, None]))
        k = np.minimum(j + 1, self._end[:, None])
        dt = self._t[k] - self._t[j]
        frac = np.divide(tc - self._t[j], dt, out=np.zeros_like(tc), where=dt > 0)
        frac = np.clip(frac, 0.0, 1.0)
        xy = self._xy[j] + frac[..., None] * (self._xy[k] - self._xy[j])
        return xy, present

    def positions(self, t: float) -> np.ndarray:
        """``(M', 3)`` float64 ``[id, x_m, y_m]`` of the pedestrians present at time ``t`` seconds."""
        xy, present = self.positions_at(np.array([float(t)]))
        here = present[:, 0]
        out = np.empty((int(here.sum()), 3))
        out[:, 0] = self._ids[here]
        out[:, 1:] = xy[here, 0]
        return out

    def appearances(self, t0: float, t1: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The pedestrians who appear (their first knot) at a time in ``(t0, t1]``.

        Returns:
            ``ids (K,)`` int64, ``times (K,)`` seconds and ``xy (K, 2)`` metres of each appearance,
            in time order (ties by id order). Everyone present at the start of a crowd appears
            then (t = 0 for the built-in crowds).
        """
        if self._ids.size == 0:
            return np.zeros(0, np.int64), np.zeros(0), np.zeros((0, 2))
        hit = np.flatnonzero((self._first > t0) & (self._first <= t1))
        hit = hit[np.argsort(self._first[hit], kind="stable")]
        return self._ids[hit].copy(), self._first[hit].copy(), self._xy[self._start[hit]].copy()

    def appears_near(
        self, t: float, xy: np.ndarray | Sequence[float], radius: float = 1.0, since: float | None = None
    ) -> np.ndarray:
        """Ids of the pedestrians who appeared in ``(since, t]`` within ``radius`` metres of ``xy``.

        Meant to be called once per control cycle with the robot's position and
        ``since`` = the previous cycle's time, so each appearance is counted once (a person who pops
        up next to the robot is an artefact of recorded data, not a reachable situation).

        Args:
            t: seconds.
            xy: ``(2,)`` metres (the robot).
            radius: metres from ``xy`` to the person's first position.
            since: start of the window (exclusive); default ``t - 0.2`` (one planning cycle).

        Returns:
            ``(K,)`` int64 ids.
        """
        ids, _, where = self.appearances(t - 0.2 if since is None else float(since), float(t))
        centre = np.asarray(xy, dtype=np.float64).reshape(2)
        return ids[np.hypot(*(where - centre).T) <= radius]


#: Accepted entries of ``axes``: which file coordinate (and sign) becomes the map's x and y.
AXES = ("x", "-x", "y", "-y")


def axis_matrix(axes: Sequence[str]) -> np.ndarray:
    """The ``(2, 2)`` matrix ``A`` with ``A @ (x_file, y_file) = (map_x, map_y)`` for ``axes``.

    ``axes = (x, y)`` keeps the file's axes, ``(y, x)`` swaps them, ``(-x, y)`` flips x, ...

    Raises:
        ValueError: not two entries of :data:`AXES` naming x and y once each.
    """
    names = [str(a).strip() for a in axes] if isinstance(axes, (list, tuple)) else []
    if len(names) != 2 or any(a not in AXES for a in names) or {a[-1] for a in names} != {"x", "y"}:
        raise ValueError(f"axes must name x and y once each, e.g. [x, y], [y, x] or [-x, y]; got {axes!r}")
    out = np.zeros((2, 2))
    for row, name in enumerate(names):
        out[row, 0 if name[-1] == "x" else 1] = -1.0 if name.startswith("-") else 1.0
    return out


def load_eth_ucy(
    path: str | os.PathLike[str],
    offset: Sequence[float] = (0.0, 0.0),
    scale: float = 1.0,
    time_window: tuple[float, float] | None = None,
    seconds_per_frame: float = SECONDS_PER_FRAME,
    rotation_deg: float = 0.0,
    axes: Sequence[str] = ("x", "y"),
) -> TrajectoryCrowd:
    """Load a trajectory file in the ETH/UCY processed format as a replayable crowd.

    Each pedestrian's observations are interpolated linearly in time. Placement on the map:
    ``xy_map = offset + R(rotation_deg) @ (scale * A(axes) @ xy_file)`` (axis mapping first, then
    scale, then a counter-clockwise rotation about the file's origin, then the offset); time:
    ``t = (frame - first_frame) * seconds_per_frame``, so the file's first frame is ``t = 0``. With
    ``time_window = (t0, t1)`` (seconds, same clock) only observations with ``t0 <= t <= t1`` are
    kept and time is shifted so ``t0`` becomes 0.

    Args:
        path: the text file. Lines that are blank or start with ``#`` are skipped.
        offset: ``(x, y)`` metres added last.
        scale: factor applied to the file's metres, > 0.
        time_window: optional ``(t0, t1)`` seconds, ``t0 < t1``.
        seconds_per_frame: seconds per frame id, > 0.
        rotation_deg: counter-clockwise rotation, degrees.
        axes: which file coordinate becomes the map's x and y (:func:`axis_matrix`).

    Raises:
        FileNotFoundError: the file does not exist.
        ValueError: with the line number for a wrong column count, a non-numeric or non-finite
            value, a non-integer frame or id, frames out of order or a repeated (frame, id); an
            empty file; bad arguments; a window holding no observation.
    """
    off = np.asarray(offset, dtype=np.float64).reshape(-1)
    if off.size != 2 or not np.isfinite(off).all():
        raise ValueError(f"offset must be finite (x, y) metres, got {offset}")
    if not (math.isfinite(scale) and scale > 0):
        raise ValueError(f"scale must be > 0, got {scale}")
    if not (
        isinstance(rotation_deg, (int, float)) and not isinstance(rotation_deg, bool) and math.isfinite(rotation_deg)
    ):
        raise ValueError(f"rotation_deg must be a finite number of degrees, got {rotation_deg!r}")
    turn = math.radians(rotation_deg)
    place = np.array([[math.cos(turn), -math.sin(turn)], [math.sin(turn), math.cos(turn)]]) @ axis_matrix(axes)
    if not (math.isfinite(seconds_per_frame) and seconds_per_frame > 0):
        raise ValueError(f"seconds_per_frame must be > 0, got {seconds_per_frame}")
    if time_window is not None:
        if len(time_window) != 2 or not (time_window[0] < time_window[1]):
            raise ValueError(f"time_window must be (t0, t1) with t0 < t1, got {time_window}")
    file = Path(path)
    if not file.is_file():
        raise FileNotFoundError(f"trajectory file not found: {file}")
    rows: list[tuple[float, float, float, float]] = []
    seen: set[tuple[int, int]] = set()
    prev_frame = -math.inf
    with file.open() as handle:
        for lineno, line in enumerate(handle, start=1):
            text = line.strip()
            if not text or text.startswith("#"):
                continue
            cols = text.split()
            if len(cols) != 4:
                raise ValueError(f"{file}:{lineno}: expected 4 columns 'frame id x y', got {len(cols)}")
            try:
                frame, pid, x, y = (float(c) for c in cols)
            except ValueError:
                raise ValueError(f"{file}:{lineno}: non-numeric value in {text!r}") from None
            if not all(math.isfinite(v) for v in (frame, pid, x, y)):
                raise ValueError(f"{file}:{lineno}: non-finite value in {text!r}")
            if max(abs(x), abs(y)) > MAX_COORDINATE_M:
                raise ValueError(f"{file}:{lineno}: coordinate beyond {MAX_COORDINATE_M:g} m in {text!r}")
            if frame != round(frame) or pid != round(pid):
                raise ValueError(f"{file}:{lineno}: frame and id must be integers, got {cols[0]}, {cols[1]}")
            if frame < prev_frame:
                raise ValueError(f"{file}:{lineno}: frame {int(frame)} after frame {int(prev_frame)} (unsorted frames)")
            if (int(frame), int(pid)) in seen:
                raise ValueError(f"{file}:{lineno}: id {int(pid)} appears twice in frame {int(frame)}")
            seen.add((int(frame), int(pid)))
            prev_frame = frame
            rows.append((frame, pid, x, y))
    if not rows:
        raise ValueError(f"{file}: no observations (empty file)")
    data = np.array(rows)
    t = (data[:, 0] - data[:, 0].min()) * seconds_per_frame
    if time_window is not None:
        tol = 1e-9  # frame times are products of decimals: do not lose a boundary frame to rounding
        keep = (t >= time_window[0] - tol) & (t <= time_window[1] + tol)
        if not keep.any():
            raise ValueError(f"{file}: no observation inside time_window {time_window} (data spans 0..{t.max():.2f} s)")
        data, t = data[keep], np.maximum(t[keep] - time_window[0], 0.0)
    xy = (scale * data[:, 2:4]) @ place.T + off
    if not np.isfinite(xy).all() or np.abs(xy).max() > MAX_COORDINATE_M:
        raise ValueError(f"{file}: scale {scale:g} and offset {tuple(off)} put people beyond {MAX_COORDINATE_M:g} m")
    pids = data[:, 1].astype(np.int64)
    order = np.lexsort((t, pids))  # by id, then time (stable for equal times)
    pids, t, xy = pids[order], t[order], xy[order]
    uniq, first = np.unique(pids, return_index=True)
    bounds = list(first[1:]) + [pids.size]
    tracks = [(t[s:e], xy[s:e]) for s, e in zip(first, bounds)]
    return TrajectoryCrowd(uniq, tracks)


def frame_step_s(crowd: TrajectoryCrowd) -> float:
    """The smallest positive time between two knots of any track (the recording's frame step);
    0.4 s when no track has two distinct times."""
    steps = [np.diff(t) for t, _ in crowd.tracks()]
    pos = np.concatenate(steps) if steps else np.zeros(0)
    pos = pos[pos > 1e-9]
    return float(pos.min()) if pos.size else 10 * SECONDS_PER_FRAME


class RecordedCrowd:
    """A loaded recording and how the runs of a benchmark replay it.

    Run ``r`` starts ``offset(r) = (r * run_offset_s) mod period`` seconds into the recording, where
    ``period`` is the recording's span plus one frame step (so its last and first frames do not
    coincide). Without ``loop`` the run's crowd is the recording from that point to its end; with
    ``loop`` the recording repeats every ``period`` up to ``duration`` seconds. Every replayed
    person keeps their own recorded span only (a track cut by ``t = 0`` starts there; a track is
    never interpolated across the seam), and each repetition of a track gets its own id
    (``id + k * id_stride`` for the ``k``-th repetition), so the planners' tracker never sees a
    person jump.

    Args:
        base: the recording placed on the map (:func:`load_eth_ucy`), time from 0.
        run_offset_s: seconds between the starting points of consecutive runs, >= 0.
        loop: repeat the recording.
        duration: seconds of replay when looping, > 0.
    """

    def __init__(
        self, base: TrajectoryCrowd, run_offset_s: float = 0.0, loop: bool = False, duration: float = 730.0
    ) -> None:
        if not (
            isinstance(run_offset_s, (int, float))
            and not isinstance(run_offset_s, bool)
            and math.isfinite(run_offset_s)
            and run_offset_s >= 0
        ):
            raise ValueError(f"run_offset_s must be a finite number of seconds >= 0, got {run_offset_s!r}")
        if not isinstance(loop, bool):
            raise ValueError(f"loop must be true or false, got {loop!r}")
        if not (
            isinstance(duration, (int, float))
            and not isinstance(duration, bool)
            and math.isfinite(duration)
            and duration > 0
        ):
            raise ValueError(f"duration must be > 0 seconds, got {duration!r}")
        self.base = base
        self.run_offset_s = float(run_offset_s)
        self.loop = loop
        self.duration = float(duration)
        first, last = base.time_span
        self.period = (last - first) + frame_step_s(base)
        ids = base.ids
        self.id_stride = int(10 ** len(str(int(ids.max()) + 1))) if ids.size else 1

    def offset(self, run: int) -> float:
        """Seconds into the recording at which run ``run`` starts."""
        return math.fmod(int(run) * self.run_offset_s, self.period)

    def for_run(self, run: int) -> TrajectoryCrowd:
        """The crowd of run ``run`` (t = 0 is ``offset(run)`` seconds into the recording)."""
        start = self.offset(run)
        if start == 0.0 and not self.loop:
            return self.base
        end = self.duration if self.loop else self.period - start
        ids: list[int] = []
        tracks: list[tuple[np.ndarray, np.ndarray]] = []
        copies = int(math.ceil((end + start) / self.period)) + 1 if self.loop else 1
        for k in range(copies):
            shift = k * self.period - start
            for pid, (t, xy) in zip(self.base.ids, self.base.tracks()):
                tt = t + shift
                if tt[-1] < 0.0 or tt[0] > end:
                    continue
                piece = _clip_track(tt, xy, 0.0, end)
                if piece is not None:
                    ids.append(int(pid) + k * self.id_stride)
                    tracks.append(piece)
        return TrajectoryCrowd(ids, tracks)


def _clip_track(t: np.ndarray, xy: np.ndarray, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray] | None:
    """The part of a track inside ``[lo, hi]``, with interpolated knots at the cuts (None if empty)."""
    if t[-1] < lo or t[0] > hi:
        return None
    inside = (t >= lo) & (t <= hi)
    times, pts = [], []
    if t[0] < lo and t[-1] > lo:  # (a track ending exactly at lo keeps its last knot, below)
        k = int(np.searchsorted(t, lo, side="right"))
        f = (lo - t[k - 1]) / (t[k] - t[k - 1]) if t[k] > t[k - 1] else 0.0
        times.append(lo)
        pts.append(xy[k - 1] + f * (xy[k] - xy[k - 1]))
    times.extend(t[inside].tolist())
    pts.extend(xy[inside])
    if t[-1] > hi:
        k = int(np.searchsorted(t, hi, side="right"))
        f = (hi - t[k - 1]) / (t[k] - t[k - 1]) if t[k] > t[k - 1] else 0.0
        times.append(hi)
        pts.append(xy[k - 1] + f * (xy[k] - xy[k - 1]))
    return np.array(times), np.array(pts).reshape(-1, 2)


def recorded_crowd(
    path: str | os.PathLike[str],
    offset: Sequence[float] = (0.0, 0.0),
    scale: float = 1.0,
    time_window: tuple[float, float] | None = None,
    seconds_per_frame: float = SECONDS_PER_FRAME,
    rotation_deg: float = 0.0,
    axes: Sequence[str] = ("x", "y"),
    run_offset_s: float = 0.0,
    loop: bool = False,
    duration: float = 730.0,
) -> RecordedCrowd:
    """:func:`load_eth_ucy` with the per-run replay settings of :class:`RecordedCrowd`."""
    base = load_eth_ucy(path, offset, scale, time_window, seconds_per_frame, rotation_deg, axes)
    return RecordedCrowd(base, run_offset_s=run_offset_s, loop=loop, duration=duration)


# ---------------------------------------------------------------------- recorded crowds on a map
#
# ``recorded1`` / ``recorded2`` / ``recorded3``: windows of the ETH/UCY recordings of a folder, placed
# on the benchmark's map with about 6 / 12 / 20 people in view on average (docs/crowds.md,
# "Recorded crowds"). The data are not shipped: the folder is named by $NAMR_ETHUCY_DIR (or a
# crowd's ``data_dir``).

#: Recorded crowds: name -> target mean number of people in view.
RECORDED_CROWDS = {"recorded1": 6, "recorded2": 12, "recorded3": 20}
#: The environment variable naming the folder of ETH/UCY ``*.txt`` files.
DATA_DIR_ENV = "NAMR_ETHUCY_DIR"
#: Per-file (by stem) factor on the recording's time: ``biwi_eth`` was resampled from 6-frame to
#: 10-frame steps, so its people move 10/6 too fast at 0.4 s per step (the data folder's README).
DEFAULT_TIME_SCALES = {"biwi_eth": 10.0 / 6.0}
#: Settings of a recorded crowd (``conf/crowd/recorded1.yaml`` documents each) and their defaults.
RECORDED_DEFAULTS: dict[str, object] = {
    "people": None,  # target mean people in view (default: RECORDED_CROWDS[name])
    "data_dir": None,  # folder of ETH/UCY *.txt files; None = $NAMR_ETHUCY_DIR
    "time_scales": dict(DEFAULT_TIME_SCALES),
    "seconds_per_frame": SECONDS_PER_FRAME,
    "window_s": 120.0,
    "window_step_s": 2.0,
    "duration": 730.0,
    "extent_quantile": 0.01,
    "max_scale": 1.0,
    "keep_clear_m": 1.0,
    "rotate": True,
    "mirror": True,
    "attempts": 16,
    "obstacles": "detour",
}
#: What a recorded walker does where their recorded path crosses an obstacle (:mod:`bench.detours`).
OBSTACLE_RULES = ("detour", "cut")


def recorded_data_dir(
    data_dir: str | os.PathLike[str] | None = None, what: str = "recorded crowd", key: str = "the crowd's data_dir"
) -> Path:
    """The folder of ETH/UCY files: ``data_dir`` when given, else ``$NAMR_ETHUCY_DIR``.

    Raises:
        FileNotFoundError: neither is set, or the folder does not exist (one line, naming both).
    """
    if data_dir is not None and str(data_dir) != "":
        folder, source = Path(data_dir).expanduser(), key
    else:
        env = os.environ.get(DATA_DIR_ENV, "")
        if not env:
            raise FileNotFoundError(
                f"{what}: the folder of ETH/UCY *.txt recordings is named by the environment variable "
                f"{DATA_DIR_ENV}, which is not set (or set {key})"
            )
        folder, source = Path(env).expanduser(), f"${DATA_DIR_ENV}"
    if not folder.is_dir():
        raise FileNotFoundError(f"{what}: the folder {folder} ({source}) of ETH/UCY *.txt recordings does not exist")
    return folder


class Recording:
    """One ETH/UCY file in its own coordinates (time from its first frame, scaled per file).

    Attributes:
        name: the file's name.
        crowd: the whole recording (:func:`load_eth_ucy`).
        extent: ``(2, 2)`` ``[[x_lo, y_lo], [x_hi, y_hi]]`` metres: the ``q`` and ``1 - q``
            quantiles of every observed position per axis (the scene's walked area).
        step: the recording's frame step, s.
        grid: ``(T,)`` times every frame step from 0 to the end of the recording.
        counts: ``(T,)`` people present at each grid time.
    """

    def __init__(self, path: Path, seconds_per_frame: float, quantile: float) -> None:
        self.name = path.name
        self.path = Path(path)
        self.crowd = load_eth_ucy(path, seconds_per_frame=seconds_per_frame)
        pts = np.concatenate([xy for _, xy in self.crowd.tracks()])
        self.extent = np.quantile(pts, [quantile, 1.0 - quantile], axis=0)
        self.step = frame_step_s(self.crowd)
        end = self.crowd.time_span[1]
        self.grid = np.arange(0.0, end + 1e-9, self.step)
        self.counts = self.crowd.positions_at(self.grid)[1].sum(axis=0).astype(np.float64)

    @property
    def span(self) -> float:
        """Seconds from the first to the last frame."""
        return float(self.crowd.time_span[1])

    def window_starts(self, window_s: float, step_s: float) -> tuple[np.ndarray, np.ndarray, float]:
        """Candidate window starts every ``step_s`` and the mean raw count of each window.

        Returns ``(starts (S,), mean_count (S,), window)``, ``window = min(window_s, span)``.
        """
        window = min(float(window_s), self.span) if self.span > 0 else float(window_s)
        starts = np.arange(0.0, max(self.span - window, 0.0) + 1e-9, step_s)
        csum = np.concatenate([[0.0], np.cumsum(self.counts)])
        lo = np.searchsorted(self.grid, starts - 1e-9)
        hi = np.searchsorted(self.grid, starts + window + 1e-9)
        means = (csum[hi] - csum[lo]) / np.maximum(hi - lo, 1)
        return starts, means, window


class RecordingSet:
    """Every usable ETH/UCY ``*.txt`` file of a folder (sorted by name).

    Args:
        folder: the folder (:func:`recorded_data_dir`).
        time_scales: per file stem, a factor on time (``seconds_per_frame * factor``).
        seconds_per_frame: seconds per frame id.
        quantile: the walked area's quantile (:class:`Recording`).
        what: how errors name the crowd.

    Attributes:
        recordings: the usable files.
        skipped: ``"name: reason"`` for each ``*.txt`` file that could not be read.

    Raises:
        FileNotFoundError: the folder holds no usable ``*.txt`` file (one line, naming it).
    """

    def __init__(
        self,
        folder: Path,
        time_scales: dict[str, float] | None = None,
        seconds_per_frame: float = SECONDS_PER_FRAME,
        quantile: float = 0.01,
        what: str = "recorded crowd",
    ) -> None:
        self.folder = Path(folder)
        scales = dict(DEFAULT_TIME_SCALES if time_scales is None else time_scales)
        self.recordings: list[Recording] = []
        self.skipped: list[str] = []
        files = sorted(p for p in self.folder.glob("*.txt") if p.is_file())
        for path in files:
            try:
                rec = Recording(path, seconds_per_frame * float(scales.get(path.stem, 1.0)), quantile)
            except ValueError as exc:
                self.skipped.append(f"{path.name}: {str(exc).splitlines()[0]}")
                continue
            if rec.span <= 0:
                self.skipped.append(f"{path.name}: a single frame")
                continue
            self.recordings.append(rec)
        if not self.recordings:
            why = f"{len(files)} *.txt file(s), none readable ({self.skipped[0]})" if files else "no *.txt file"
            raise FileNotFoundError(
                f"{what}: the folder {self.folder} holds no usable ETH/UCY *.txt recording ({why}); "
                f"set {DATA_DIR_ENV} (or the crowd's data_dir) to a folder of 'frame id x y' files"
            )


class PlacedRecording(TrajectoryCrowd):
    """A :class:`TrajectoryCrowd` made from a window of a recording, with how it was made.

    Attributes:
        info: JSON-ready facts of the run's crowd: ``file``, ``window_start_s``, ``window_s``,
            ``rotation_deg``, ``mirror``, ``scale``, ``offset``, ``target``, ``mean_in_view``,
            ``walkers`` (in the window), ``walkers_cut`` (with at least one stretch left out),
            ``walkers_left_out`` (left out entirely: obstacles or map edge), ``stretches_left_out``
            (maximal runs of invalid knots or segments), ``dropped_start_goal`` (stretches on the
            start or goal at t = 0), ``thinned`` (walkers removed to reach the target),
            ``walkers_kept``, ``walkers_kept_cut`` (kept walkers with a stretch left out: they
            vanish at an obstacle and come back as another id), ``stretches_kept`` (the people of
            one repetition of the window), ``attempts``, ``short`` (no draw reached the target).
            The counts before ``thinned`` are over every walker of the window.
    """

    def __init__(
        self, ids: Sequence[int] | np.ndarray, tracks: Sequence[tuple[np.ndarray, np.ndarray]], info: dict[str, Any]
    ) -> None:
        super().__init__(ids, tracks)
        self.info = info


def free_bbox(occ: OccupancyMap) -> np.ndarray:
    """``(2, 2)`` ``[[x_lo, y_lo], [x_hi, y_hi]]`` metres: the bounding box of the map's free cells."""
    free = occ.free
    rows, cols = np.nonzero(free)
    if rows.size == 0:
        raise ValueError("the map has no free cell for a recorded crowd")
    res = float(occ.resolution)
    lo = occ.grid_to_world(np.array([[cols.min(), rows.max()]], dtype=np.float64))[0] - res / 2
    hi = occ.grid_to_world(np.array([[cols.max(), rows.min()]], dtype=np.float64))[0] + res / 2
    return np.array([lo, hi])


def _transform(k: int, mirror: bool) -> np.ndarray:
    """``(2, 2)``: mirror x (optional), then rotate by ``k * 90`` degrees counter-clockwise."""
    flip = np.diag([-1.0, 1.0]) if mirror else np.eye(2)
    c, s = [(1, 0), (0, 1), (-1, 0), (0, -1)][k % 4]
    return np.array([[c, -s], [s, c]], dtype=np.float64) @ flip


def _valid_pieces(
    t: np.ndarray, xy: np.ndarray, occ: OccupancyMap, radius: float
) -> tuple[list[tuple[np.ndarray, np.ndarray]], int]:
    """The stretches of a track whose knots and segments keep ``radius`` from obstacles and the
    map's edge, and the number of stretches left out (maximal runs of invalid knots or segments)."""
    knot_ok = np.asarray(occ.is_free_m(xy, radius), dtype=np.bool_).reshape(-1)
    if t.size > 1:
        seg_ok = np.asarray(occ.segment_free_m(xy[:-1], xy[1:], radius), dtype=np.bool_).reshape(-1)
        seg_ok = seg_ok & knot_ok[:-1] & knot_ok[1:]
    else:
        seg_ok = np.zeros(0, dtype=bool)
    pieces: list[tuple[np.ndarray, np.ndarray]] = []
    left_out = 0
    start = None  # first knot of the current valid piece
    bad = False  # inside an invalid run
    for j in range(t.size):
        if not knot_ok[j]:
            if start is not None:
                pieces.append((t[start:j], xy[start:j]))
                start = None
            if not bad:
                left_out += 1
                bad = True
            continue
        if start is None:
            start = j
        elif not seg_ok[j - 1]:  # both knots valid but the segment between them is not
            pieces.append((t[start:j], xy[start:j]))
            left_out += 0 if bad else 1
            start = j
        bad = False
    if start is not None:
        pieces.append((t[start:], xy[start:]))
    pieces = [(pt, pxy) for pt, pxy in pieces if pt[-1] - pt[0] > 1e-9]  # a single instant: nobody to see
    return pieces, left_out


def _place_window(
    rec: Recording,
    start: float,
    window: float,
    k: int,
    mirror: bool,
    u: np.ndarray,
    occ: OccupancyMap,
    keep_clear: np.ndarray,
    keep_clear_m: float,
    radius: float,
    max_scale: float,
    detours: Detours | None = None,
) -> tuple[list[tuple[int, np.ndarray, np.ndarray]], dict, set[int]]:
    """One window of ``rec`` placed on the map, walked round obstacles where ``detours`` can
    (:mod:`bench.detours`) and cut where still invalid: ``[(walker, t, xy)]``, info and the walkers
    with a stretch left out."""
    A = _transform(k, mirror)
    corners = np.array([[x, y] for x in rec.extent[:, 0] for y in rec.extent[:, 1]]) @ A.T
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    box = free_bbox(occ)
    size = np.maximum(hi - lo, 1e-6)
    room = box[1] - box[0]
    scale = float(min(max_scale, *(room / size)))
    offset = box[0] + u * np.maximum(room - scale * size, 0.0) - scale * lo
    pieces: list[tuple[int, np.ndarray, np.ndarray]] = []
    walkers = cut = gone = stretches = at_ends = walked_round = not_round = 0
    cut_ids: set[int] = set()
    for pid, (t, xy) in zip(rec.crowd.ids, rec.crowd.tracks()):
        clipped = _clip_track(t, xy, start, start + window)
        if clipped is None:
            continue
        wt, wxy = clipped
        walkers += 1
        wt = wt - start
        placed = (scale * wxy) @ A.T + offset
        if detours is not None:
            wt, placed, n_round, n_failed = detours.reroute(wt, placed)
            walked_round += n_round
            not_round += n_failed
            if n_round:  # the detours delay the rest of the track: keep the window's span
                clipped = _clip_track(wt, placed, 0.0, window)
                if clipped is None:
                    continue
                wt, placed = clipped
        valid, n_bad = _valid_pieces(wt, placed, occ, radius)
        kept = []
        for pt, pxy in valid:
            if pt[0] <= 1e-9 and keep_clear.size and (np.hypot(*(keep_clear - pxy[0]).T) < keep_clear_m).any():
                at_ends += 1  # standing on the start or the goal at t = 0: this stretch is left out
                continue
            kept.append((pt, pxy))
        stretches += n_bad
        cut += n_bad > 0
        if n_bad:
            cut_ids.add(int(pid))
        gone += n_bad > 0 and not valid
        pieces.extend((int(pid), pt, pxy) for pt, pxy in kept)
    mean = sum(float(pt[-1] - pt[0]) for _, pt, _ in pieces) / window
    info = {
        "file": rec.name,
        "window_start_s": round(float(start), 3),
        "window_s": round(float(window), 3),
        "rotation_deg": 90 * (k % 4),
        "mirror": bool(mirror),
        "scale": round(scale, 4),
        "offset": [round(float(v), 3) for v in offset],
        "walkers": walkers,
        "walkers_cut": int(cut),
        "walkers_left_out": int(gone),
        "stretches_left_out": int(stretches),
        "dropped_start_goal": int(at_ends),
        "detours": int(walked_round),
        "detours_failed": int(not_round),
        "mean_in_view": mean,
    }
    return pieces, info, cut_ids


def place_recorded_crowd(
    recordings: RecordingSet,
    occ: OccupancyMap,
    people: float,
    seed: int,
    keep_clear: np.ndarray | Sequence[Sequence[float]] = (),
    radius: float = 0.3,
    window_s: float = 120.0,
    window_step_s: float = 2.0,
    duration: float = 730.0,
    max_scale: float = 1.0,
    keep_clear_m: float = 1.0,
    rotate: bool = True,
    mirror: bool = True,
    attempts: int = 16,
    obstacles: str = "detour",
) -> PlacedRecording:
    """A recorded crowd of about ``people`` people in view on ``occ``, drawn from ``seed``.

    The rule (docs/crowds.md, "Recorded crowds"):

    1. Candidate windows: every ``window_step_s`` of every recording, ``min(window_s, span)`` long,
       whose mean raw count of people is at least ``people``. The seed picks a recording with such
       windows (each equally likely), one of its windows, a rotation by ``0/90/180/270`` degrees
       (``rotate``), a mirror (``mirror``) and where the scene goes.
    2. Placement: the scene's walked area (:attr:`Recording.extent`), rotated, is scaled by
       ``min(max_scale, fit)`` (``fit``: the largest factor that puts it inside the bounding box of
       the map's free cells; ``max_scale = 1`` keeps real speeds) and put inside that box (where the
       box has room to spare, at a seed-drawn place).
    3. Obstacles: a walker's disc of ``radius`` must keep clear of obstacles and stay on the map
       (knots and segments checked). With ``obstacles="detour"`` a blocked inner stretch is walked
       round (:class:`bench.detours.Detours`: the shortest way round at the walker's own speed, the
       rest of the track later by the time it adds); what is still blocked (``"cut"``: every blocked
       stretch) is left out: the track is split there, each stretch a person of its own id. A stretch present at t = 0 within ``keep_clear_m`` of a point of
       ``keep_clear`` (the robot's start and goal) is left out too.
    4. Density: the window is accepted when its mean number of people in view (after 3.) is at
       least ``people``; then whole walkers are removed in a seed-drawn order until the mean is the
       closest to ``people``. Up to ``attempts`` draws; if none is dense enough the densest is used
       as it is (``info["short"]``).
    5. The window repeats every ``window + frame step`` up to ``duration`` s, each repetition with
       its own ids (nobody is interpolated across the seam).

    Returns:
        A :class:`PlacedRecording` (``info`` says what was drawn and how much was left out).

    Raises:
        ValueError: ``obstacles`` is not one of :data:`OBSTACLE_RULES`.
    """
    if obstacles not in OBSTACLE_RULES:
        raise ValueError(f"obstacles must be one of {', '.join(OBSTACLE_RULES)}, got {obstacles!r}")
    detours = Detours(occ, radius) if obstacles == "detour" else None
    rng = np.random.default_rng(int(seed))
    clear = np.asarray(keep_clear, dtype=np.float64).reshape(-1, 2)
    windows = [rec.window_starts(window_s, window_step_s) for rec in recordings.recordings]
    dense = [np.flatnonzero(means >= people) for _, means, _ in windows]
    usable = [i for i, d in enumerate(dense) if d.size]
    if not usable:  # nobody reaches the target: the densest window of each recording
        usable = list(range(len(windows)))
        dense = [np.array([int(np.argmax(w[1]))]) for w in windows]
    best: tuple[list, dict, set[int]] | None = None
    tries = 0
    for tries in range(1, max(int(attempts), 1) + 1):
        i = usable[int(rng.integers(len(usable)))]
        starts, _, window = windows[i]
        start = float(starts[dense[i][int(rng.integers(dense[i].size))]])
        k = int(rng.integers(4)) if rotate else 0
        flip = bool(rng.random() < 0.5) if mirror else False
        u = rng.random(2)
        placed = _place_window(
            recordings.recordings[i], start, window, k, flip, u, occ, clear, keep_clear_m, radius, max_scale, detours
        )
        if best is None or placed[1]["mean_in_view"] > best[1]["mean_in_view"] or placed[1]["mean_in_view"] >= people:
            best = placed
        if placed[1]["mean_in_view"] >= people:
            break
    assert best is not None
    pieces, info, cut_ids = best
    window = float(info["window_s"])
    short = info["mean_in_view"] < people
    thinned = 0
    if not short:  # remove whole walkers (seed-drawn order) until the mean is closest to the target
        walkers = sorted({w for w, _, _ in pieces})
        share = {w: 0.0 for w in walkers}
        for w, pt, _ in pieces:
            share[w] += float(pt[-1] - pt[0]) / window
        order = [walkers[j] for j in rng.permutation(len(walkers))]
        total = 0.0
        keep: list[int] = []
        for w in order:
            if total >= people:
                break
            if total + share[w] - people > people - total and keep:  # adding overshoots more than stopping
                break
            keep.append(w)
            total += share[w]
        kept = set(keep)
        thinned = len(walkers) - len(kept)
        pieces = [p for p in pieces if p[0] in kept]
        info["mean_in_view"] = total
    step = recordings.recordings[[r.name for r in recordings.recordings].index(info["file"])].step
    period = window + step
    n = len(pieces)
    stride = int(10 ** len(str(max(n, 1))))
    ids: list[int] = []
    tracks: list[tuple[np.ndarray, np.ndarray]] = []
    for rep in range(int(math.ceil(duration / period)) + 1):
        for j, (_, pt, pxy) in enumerate(pieces):
            piece = _clip_track(pt + rep * period, pxy, 0.0, duration)
            if piece is not None and piece[0][-1] - piece[0][0] > 1e-9:
                ids.append(j + rep * stride)
                tracks.append(piece)
    info.update(
        {
            "target": float(people),
            "mean_in_view": round(float(info["mean_in_view"]), 3),
            "walkers_kept": len({w for w, _, _ in pieces}),
            "walkers_kept_cut": len({w for w, _, _ in pieces} & cut_ids),
            "stretches_kept": n,
            "thinned": int(thinned),
            "attempts": tries,
            "short": bool(short),
        }
    )
    return PlacedRecording(ids, tracks, info)
