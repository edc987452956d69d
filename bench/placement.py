"""Recorded crowds on a map: ``recorded1`` / ``recorded2`` / ``recorded3``.

Windows of the ETH/UCY recordings of a folder, placed on the benchmark's map with about 6 / 12 / 20
people in view on average (docs/crowds.md, "Recorded crowds"): :class:`RecordingSet` reads the
folder, :func:`place_recorded_crowd` draws one run's crowd from its seed (window, rotation,
mirror, place), walks each walker round the map's obstacles (:mod:`bench.detours`) or leaves them
out there, and thins it to the target density. The data are not shipped: the folder is named by
``$NAMR_ETHUCY_DIR`` (or a crowd's ``data_dir``). The tracks and the file reader are
:mod:`bench.recorded`.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from bench.detours import Detours, blocked_runs, clear_knots
from bench.recorded import SECONDS_PER_FRAME, TrajectoryCrowd, clip_track, frame_step_s, load_eth_ucy
from plugin.world.occupancy import OccupancyMap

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
    "lead_in_s": 30.0,
    "react_to_robot": False,
}
#: What a recorded walker does where their recorded path crosses an obstacle (:mod:`bench.detours`).
OBSTACLE_RULES = ("detour", "cut")
#: s: a lead-in's heading is the walker's mean velocity over this much of their first recorded stretch
LEAD_IN_HEADING_S = 0.8
#: s: the lead-in's path is checked for obstacles at this time step
LEAD_IN_STEP_S = 0.1
#: m: a lead-in may start this far beyond the map's edge (the robot sees people coming from there)
LEAD_IN_OFF_MAP_M = 3.0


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
    map's edge, and the number of stretches left out (maximal runs of invalid knots or segments,
    :func:`bench.detours.blocked_runs`)."""
    runs = blocked_runs(*clear_knots(occ, xy, radius))
    pieces: list[tuple[np.ndarray, np.ndarray]] = []
    start = 0  # first knot of the current valid piece
    for last_clear, next_clear in runs:
        if last_clear >= start:
            pieces.append((t[start : last_clear + 1], xy[start : last_clear + 1]))
        start = next_clear
    if start < t.size:
        pieces.append((t[start:], xy[start:]))
    pieces = [(pt, pxy) for pt, pxy in pieces if pt[-1] - pt[0] > 1e-9]  # a single instant: nobody to see
    return pieces, len(runs)


def approach_map(occ: OccupancyMap, margin_m: float = LEAD_IN_OFF_MAP_M) -> OccupancyMap:
    """``occ`` with ``margin_m`` of free floor added round it: where people may walk in from."""
    n = int(math.ceil(margin_m / occ.resolution))
    free = np.pad(occ.free, n, constant_values=True)
    origin = np.asarray(occ.origin, dtype=np.float64) - n * occ.resolution
    return OccupancyMap(free, resolution=occ.resolution, origin=(float(origin[0]), float(origin[1])))


def lead_in(
    t: np.ndarray, xy: np.ndarray, occ: OccupancyMap, radius: float, seconds: float
) -> tuple[np.ndarray, np.ndarray, float]:
    """A stretch that starts after t = 0, walked into from where its walker came from.

    A recorded person appears where the recording first saw them: at the edge of the camera's
    view, which on the map is open floor. Nobody materialises there: they walked in. The lead-in
    puts the walker on the straight line behind their first position, at their mean velocity over
    the first :data:`LEAD_IN_HEADING_S` of the stretch, for up to ``seconds`` before it (never
    before t = 0), as far back as the disc of ``radius`` keeps clear of obstacles and on ``occ``
    (checked every :data:`LEAD_IN_STEP_S`). A stretch that starts at a block gets little or none:
    that is where its walker came from. With ``occ`` the :func:`approach_map` of the map, people
    who enter at the map's edge walk in from up to :data:`LEAD_IN_OFF_MAP_M` beyond it.

    Args:
        t: ``(K,)`` s, the stretch's times; xy: ``(K, 2)`` m.
        occ: where the walker may have come from (the map, or its :func:`approach_map`); radius: the
            walker's disc, m; seconds: the longest lead-in, s (0: none).

    Returns:
        ``(t, xy, added)``: the stretch with one knot in front (or unchanged) and the seconds added.
    """
    longest = min(float(seconds), float(t[0]))
    if longest < LEAD_IN_STEP_S:
        return t, xy, 0.0
    k = min(int(np.searchsorted(t, t[0] + LEAD_IN_HEADING_S)), t.size - 1)
    if t[k] - t[0] <= 1e-9:
        return t, xy, 0.0
    v = (xy[k] - xy[0]) / (t[k] - t[0])
    taus = LEAD_IN_STEP_S * np.arange(1, int(longest / LEAD_IN_STEP_S + 1e-9) + 1)
    back = xy[0] - taus[:, None] * v  # (S, 2): where they were taus seconds earlier
    ok = np.asarray(occ.is_free_m(back, radius), dtype=np.bool_)
    n = int(ok.size if ok.all() else np.argmin(ok))  # steps before the first blocked one
    while n and not bool(occ.segment_free_m(back[n - 1][None], xy[0][None], radius)[0]):
        n -= 1
    if n == 0:
        return t, xy, 0.0
    added = float(taus[n - 1])
    return np.concatenate([[t[0] - added], t]), np.concatenate([back[n - 1][None], xy]), added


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
    lead_in_s: float = 0.0,
    approach: OccupancyMap | None = None,
) -> tuple[list[tuple[int, np.ndarray, np.ndarray]], dict, set[int]]:
    """One window of ``rec`` placed on the map, walked round obstacles where ``detours`` can
    (:mod:`bench.detours`), cut where still invalid and walked into (:func:`lead_in` on
    ``approach``, default ``occ``, up to ``lead_in_s``): ``[(walker, t, xy)]``, info and the
    walkers with a stretch left out."""
    A = _transform(k, mirror)
    corners = np.array([[x, y] for x in rec.extent[:, 0] for y in rec.extent[:, 1]]) @ A.T
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    box = free_bbox(occ)
    size = np.maximum(hi - lo, 1e-6)
    room = box[1] - box[0]
    scale = float(min(max_scale, *(room / size)))
    offset = box[0] + u * np.maximum(room - scale * size, 0.0) - scale * lo
    pieces: list[tuple[int, np.ndarray, np.ndarray]] = []
    walkers = cut = gone = stretches = at_ends = walked_round = not_round = lead_ins = 0
    led_in = 0.0
    cut_ids: set[int] = set()
    for pid, (t, xy) in zip(rec.crowd.ids, rec.crowd.tracks()):
        clipped = clip_track(t, xy, start, start + window)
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
                clipped = clip_track(wt, placed, 0.0, window)
                if clipped is None:
                    continue
                wt, placed = clipped
        valid, n_bad = _valid_pieces(wt, placed, occ, radius)
        kept = []
        for pt, pxy in valid:
            pt, pxy, added = lead_in(pt, pxy, occ if approach is None else approach, radius, lead_in_s)
            lead_ins += added > 0
            led_in += added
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
        "lead_ins": int(lead_ins),
        "lead_in_total_s": round(led_in, 3),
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
    lead_in_s: float = 30.0,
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
       ``keep_clear`` (the robot's start and goal) is left out too. A stretch that starts after
       t = 0 is walked into from up to ``lead_in_s`` before, from a block, t = 0 or up to
       :data:`LEAD_IN_OFF_MAP_M` beyond the map's edge (:func:`lead_in`; 0: it appears where the
       recording first saw its walker).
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
    approach = approach_map(occ) if lead_in_s > 0 else None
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
            recordings.recordings[i],
            start,
            window,
            k,
            flip,
            u,
            occ,
            clear,
            keep_clear_m,
            radius,
            max_scale,
            detours,
            lead_in_s,
            approach,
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
            piece = clip_track(pt + rep * period, pxy, 0.0, duration)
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
