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

The recorded crowds on a map (``recorded1/2/3``: windows of a folder of recordings placed on the
benchmark's maps) are built in :mod:`bench.placement`.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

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
        return self.positions_each(np.broadcast_to(ts[None, :], (self._ids.size, ts.size)))

    def positions_each(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Every pedestrian's position at their own times.

        Args:
            times: ``(M, T)`` seconds: row ``i`` for pedestrian ``i`` (``ids`` order).

        Returns:
            ``xy (M, T, 2)`` metres (clamped to the track's ends outside its span) and
            ``present (M, T)`` bool, as :meth:`positions_at`.
        """
        ts = np.asarray(times, dtype=np.float64)
        m = self._ids.size
        if m == 0:
            return np.zeros((0, ts.shape[-1], 2)), np.zeros((0, ts.shape[-1]), dtype=bool)
        ts = ts.reshape(m, -1)
        present = (ts >= self._first[:, None]) & (ts <= self._last[:, None])
        tc = np.clip(ts, self._first[:, None], self._last[:, None])  # (M, T)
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
                piece = clip_track(tt, xy, 0.0, end)
                if piece is not None:
                    ids.append(int(pid) + k * self.id_stride)
                    tracks.append(piece)
        return TrajectoryCrowd(ids, tracks)


def clip_track(t: np.ndarray, xy: np.ndarray, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray] | None:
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
