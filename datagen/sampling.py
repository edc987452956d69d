"""One dataset sample as a pure function of ``(seed, index)``: map, A* path, points, labels."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from datagen.astar import passable_mask, shortest_path_masked
from datagen.labels import label_points
from datagen.families import draw_map, family_code
from datagen.maps import MapSpec, draw_start_goal
from plugin.guidance.features import sample_points


@dataclass(frozen=True)
class SampleSpec:
    """What every sample of a dataset shares.

    Attributes:
        map: obstacle and start/goal spec.
        num_points: points per cloud N >= 2.
        clearance: A* clearance, pixels.
        label_radius: pixels.
        max_draws: maps drawn (from the sample's generator) before giving up on a solvable one.
        families: ``((name, weight), ...)`` map families (:mod:`datagen.families`) and their
            probabilities (summing to 1). With one family no draw picks it, so a dataset of the
            paper's ``random`` family alone has the bytes it had before families existed.
    """

    map: MapSpec
    num_points: int
    clearance: float
    label_radius: float
    max_draws: int
    families: tuple[tuple[str, float], ...] = (("random", 1.0),)

    def pick_family(self, rng: np.random.Generator) -> str:
        """The family of one sample: the only one, or one draw from ``rng`` by weight."""
        if len(self.families) == 1:
            return self.families[0][0]
        weights = np.array([w for _, w in self.families], dtype=np.float64)
        return self.families[int(rng.choice(len(self.families), p=weights / weights.sum()))][0]


class UnsolvableError(RuntimeError):
    """No draw of the sample's generator gave a map with a path (obstacles far too dense)."""


def sample_rng(seed: int, index: int) -> np.random.Generator:
    """The generator of sample ``index``: ``default_rng(SeedSequence([seed, index]))``."""
    return np.random.default_rng(np.random.SeedSequence([seed, index]))


def make_sample(
    spec: SampleSpec, seed: int, index: int, timings: dict[str, float] | None = None
) -> dict[str, np.ndarray]:
    """Generate sample ``index`` of the dataset with ``seed``; identical on every machine and run.

    A map without a start/goal pair or without a path is redrawn from the same generator.

    Args:
        spec: the dataset's sample spec.
        seed, index: non-negative ints.
        timings: when given, seconds spent per stage are added to keys ``map``, ``astar``,
            ``points``, ``labels``.

    Returns:
        One row of every per-sample dataset of :data:`datagen.schema.DTYPES` except ``split``:
        ``maps (H, W) uint8``, ``points (N, 2)``, ``labels (N,)``, ``start (2,)``, ``goal (2,)``,
        ``path (K, 2)`` (unpadded), ``path_len``, ``cost``, ``seed``, ``index``, ``family`` (0-d arrays).

    Raises:
        UnsolvableError: after ``spec.max_draws`` maps without a path.
    """
    rng = sample_rng(seed, index)
    min_dist = spec.map.min_start_goal_dist * spec.map.scale
    clock = time.perf_counter
    family = spec.pick_family(rng)
    for _ in range(spec.max_draws):
        t0 = clock()
        free = draw_map(family, spec.map, rng)
        passable = passable_mask(free, spec.clearance)
        ends = draw_start_goal(passable, min_dist, rng)
        t1 = clock()
        found = None if ends is None else shortest_path_masked(passable, *ends)
        t2 = clock()
        if timings is not None:
            timings["map"] = timings.get("map", 0.0) + (t1 - t0)
            timings["astar"] = timings.get("astar", 0.0) + (t2 - t1)
        if found is None or ends is None:
            continue
        path, cost = found
        start, goal = ends
        points = sample_points(free, spec.num_points, start, goal, rng)
        t3 = clock()
        labels = label_points(points, path, spec.label_radius, free.shape)
        if timings is not None:
            timings["points"] = timings.get("points", 0.0) + (t3 - t2)
            timings["labels"] = timings.get("labels", 0.0) + (clock() - t3)
        return {
            "maps": free.view(np.uint8),
            "points": points.astype(np.int16),
            "labels": labels,
            "start": np.array(start, dtype=np.int16),
            "goal": np.array(goal, dtype=np.int16),
            "path": path.astype(np.int16),
            "path_len": np.array(path.shape[0], dtype=np.int32),
            "cost": np.array(cost, dtype=np.float64),
            "seed": np.array(seed, dtype=np.int64),
            "index": np.array(index, dtype=np.int64),
            "family": np.array(family_code(family), dtype=np.uint8),
        }
    raise UnsolvableError(
        f"sample {index} (seed {seed}, family {family}): no map with a start-goal path in {spec.max_draws} draws; "
        f"lower the obstacle counts/sizes, clearance or min_start_goal_dist"
    )
