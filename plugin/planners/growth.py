"""Growth of the time-based root tree and the sub-trees: Algorithm 1's loop body and Extend.

:class:`Growth` is a component of :class:`plugin.planners.core.TreePlanner` (``planner.growth``):
the planner builds it with the tree and the motion checker it shares, hands it each problem's parts
(:meth:`Growth.start`: goal, sampler, sub-trees) and each cycle's crowd prediction
(:meth:`Growth.set_prediction`), and calls :meth:`Growth.grow`.
"""

from __future__ import annotations

import time

import numpy as np

from collections.abc import Callable

from plugin.interfaces import PositionSampler
from plugin.planners.config import RiskRRTConfig
from plugin.planners.subtrees import SubTreeForest, SubTreeGuide
from plugin.planners.tree import TimeTree
from plugin.planners.validity import MotionChecker
from plugin.world.risk import least_cost_nodes
from plugin.world.robot import RobotModel

__all__ = ["CandidateStore", "Growth"]


class CandidateStore:
    """Extend's checked candidates of root-tree nodes, kept while the node and the prediction are.

    Within a cycle the nearest node of many samples is the same (the root, a frontier node), and
    its candidates (:meth:`plugin.planners.validity.MotionChecker.check_motions`) depend only on the
    node and the crowd prediction: they are checked once and looked up afterwards. The store is
    valid for one :attr:`plugin.planners.tree.TimeTree.version` and one prediction (the very
    ``means`` / ``sigmas`` arrays); anything else starts it over.

    A node whose every candidate is rejected or already taken by a child is *dead* (Extend can add
    nothing to it while the store is valid). In cycles whose crowd prediction is empty
    :meth:`Growth._nearest` passes over dead nodes, so a sample goes to the nearest node that can
    still grow instead of being lost on a frontier closed by walls (docs/planners.md).
    """

    def __init__(self) -> None:
        self.version = -1
        self.means: np.ndarray | None = None
        self.sigmas: np.ndarray | None = None
        self.done = np.zeros(0, dtype=bool)
        self.dead = np.zeros(0, dtype=bool)
        self.arrays: list[np.ndarray] = []  # controls, ends, ok, P_collision, P_static: (cap, K, ...)

    def start(self, version: int, means: np.ndarray, sigmas: np.ndarray) -> None:
        """Forget everything unless already valid for ``version`` and this prediction."""
        if not self.valid_for(version, means, sigmas):
            self.version, self.means, self.sigmas = version, means, sigmas
            self.done[:] = False
            self.dead[:] = False

    def valid_for(self, version: int, means: np.ndarray, sigmas: np.ndarray) -> bool:
        """Whether the store holds ``version``'s candidates under this very prediction."""
        return self.version == version and self.means is means and self.sigmas is sigmas

    def dead_mask(self, size: int) -> np.ndarray:
        """``(n,)`` bool, ``n = min(size, capacity)``: the first nodes, True where dead."""
        return self.dead[:size]

    def mark_dead(self, nodes: np.ndarray | int) -> None:
        """Extend can add nothing more to ``nodes`` (already checked, so within the capacity)."""
        self.dead[nodes] = True

    def missing(self, nodes: np.ndarray, size: int) -> np.ndarray:
        """The distinct ``nodes`` (of a tree of ``size`` nodes) not checked yet, ascending."""
        if self.done.shape[0] < size:
            done = np.zeros(max(2 * self.done.shape[0], size, 64), dtype=bool)
            done[: self.done.shape[0]] = self.done
            self.done = done
            dead = np.zeros(done.shape[0], dtype=bool)
            dead[: self.dead.shape[0]] = self.dead
            self.dead = dead
        todo = nodes[~self.done[nodes]]
        return np.unique(todo) if todo.size > 1 else todo

    def put(self, nodes: np.ndarray, *values: np.ndarray) -> None:
        """Store the candidates (``values``: controls, ends, ok, P_collision, P_static of ``nodes``)."""
        cap = self.done.shape[0]
        if not self.arrays or self.arrays[0].shape[0] < cap:
            grown = [np.empty((cap,) + v.shape[1:], dtype=v.dtype) for v in values]
            for new, old in zip(grown, self.arrays):
                new[: old.shape[0]] = old
            self.arrays = grown
        for arr, v in zip(self.arrays, values):
            arr[nodes] = v
        self.done[nodes] = True

    def get(self, nodes: np.ndarray) -> list[np.ndarray]:
        """Controls, ends, ok, P_collision, P_static of ``nodes`` ``(b,)``: ``(b, K, ...)`` copies."""
        return [arr[nodes] for arr in self.arrays]


def _no_subtrees(xy: np.ndarray) -> int:
    raise RuntimeError("grow_subtree called without sub-trees")


class Growth:
    """Growth iterations (sequential and batched), Extend, findClosestTree and Meet of one planner.

    Args:
        config: the planner's parameters.
        robot: limits and footprint.
        rng: the planner's generator (samples).
        tree: the root tree the planner owns.
        checker: the planner's motion checker (Extend's candidates).

    Attributes:
        goal_node: a root-tree node in the goal region, or -1 (growth stops early once there is one;
            the planner sets it again after its re-check prunes).
    """

    def __init__(
        self, config: RiskRRTConfig, robot: RobotModel, rng: np.random.Generator, tree: TimeTree, checker: MotionChecker
    ) -> None:
        self.config, self.robot, self.rng, self.tree, self.checker = config, robot, rng, tree, checker
        self.forest: SubTreeForest | None = None
        self.guide: SubTreeGuide | None = None
        self.sampler: PositionSampler | None = None
        self.goal = np.zeros(2)
        self.goal_node = -1
        self.means = np.zeros((0, config.horizon_steps + 1, 2))
        self.sigmas = np.ones((0, config.horizon_steps + 1))
        self._grow_subtree: Callable[[np.ndarray], int] = _no_subtrees
        self._control_cache: dict[tuple[float, float], np.ndarray] = {}
        self._candidates = CandidateStore()

    def start(
        self,
        goal: np.ndarray,
        sampler: PositionSampler | None,
        forest: SubTreeForest | None = None,
        guide: SubTreeGuide | None = None,
        grow_subtree: Callable[[np.ndarray], int] = _no_subtrees,
    ) -> None:
        """A new problem: the goal ``(2,)`` m, the sampler slot, the sub-trees with their guide and
        the planner's sub-tree step (``grow_subtree(xy) -> new sub-tree node or -1``)."""
        self.goal, self.sampler, self.forest, self.guide = goal, sampler, forest, guide
        self._grow_subtree = grow_subtree
        self.goal_node = -1

    def set_prediction(self, means: np.ndarray, sigmas: np.ndarray) -> None:
        """This cycle's crowd prediction: ``means (M, T, 2)`` m and ``sigmas (M, T)`` m."""
        self.means, self.sigmas = means, sigmas

    def grow(self, first: bool, t_start: float) -> int:
        """Grow for the cycle's budget; returns the number of growth iterations done.

        ``budget: time`` grows until ``time_per_cycle`` seconds after ``t_start`` (the start of the
        step, so the whole step takes about that long), after the ``initial_iterations`` if any.

        Iterations run in chunks of ``batch_size`` (see :meth:`grow_batch`); while the sub-tree guide
        has targets they run one by one (each report decides the next target). Growth ends early once
        a node lies in the goal region or the tree is full.
        """
        cfg = self.config
        extra = cfg.initial_iterations if first else 0
        deadline = t_start + cfg.time_per_cycle
        budget = cfg.iterations_per_cycle + extra if cfg.budget == "iterations" else extra
        done = 0

        def more() -> bool:
            if self.goal_node >= 0 or self.tree.full:
                return False
            return done < budget or (cfg.budget == "time" and time.perf_counter() < deadline)

        while more():
            if self.guide is not None and self.guide.active:
                self.grow_once()
                done += 1
            else:
                n = cfg.batch_size if cfg.budget == "time" and done >= budget else min(cfg.batch_size, budget - done)
                done += self.grow_batch(max(n, 1))
        return done

    def grow_once(self) -> int:
        """One iteration of Algorithm 1's loop; returns the new root-tree node or -1."""
        new = -1
        guide, forest = self.guide, self.forest
        target = guide.target() if guide is not None and guide.active else None
        if target is not None:
            assert guide is not None
            new = self.extend(target)
            d = float(np.hypot(*(self.tree.states[new, :2] - target))) if new >= 0 else np.inf
            guide.report(d)
        else:
            assert self.sampler is not None
            x_rand = self.sampler.sample(self.rng)
            if forest is None or forest.full or self.sampler.for_root_tree or self._root_is_closest(x_rand):
                # a full forest cannot take the sample, and a guide's sample for the root tree
                # (PositionSampler.for_root_tree) skips findClosestTree: the root tree grows
                new = self.extend(x_rand)
            else:
                sub = self._grow_subtree(x_rand)
                if sub >= 0 and guide is not None and not guide.active:
                    self._meet_from_subtree(sub)
        self._after_extend(new)
        return new

    def grow_batch(self, n: int) -> int:
        """``n`` iterations of Algorithm 1's loop (no active guide), root-tree Extends batched.

        Samples are drawn and routed (``findClosestTree``, except those the sampler marks
        ``for_root_tree``) one by one, sub-tree work is done at once;
        the Extends of the samples routed to the root tree run as one vectorised
        :meth:`extend_many`, so within a batch an Extend does not see the nodes the others add
        (``batch_size = 1`` is the strictly sequential algorithm). Returns ``n``.
        """
        forest, guide = self.forest, self.guide
        targets = []
        assert self.sampler is not None
        root: tuple[np.ndarray, ...] | None = None  # the root tree does not change within the batch
        for _ in range(n):
            x_rand = self.sampler.sample(self.rng)
            if forest is None or forest.full or self.sampler.for_root_tree:
                targets.append(x_rand)
                continue
            if root is None:
                root = self._root_xy()
            if self._root_is_closest(x_rand, root):
                targets.append(x_rand)
                continue
            sub = self._grow_subtree(x_rand)
            if sub >= 0 and guide is not None and not guide.active:
                self._meet_from_subtree(sub, root)
            self.sampler.record_growth(None)
        if targets:
            for new in self.extend_many(np.array(targets)):
                self._after_extend(int(new))
        return n

    def _after_extend(self, new: int) -> None:
        if new >= 0:
            if self.guide is not None and not self.guide.active:
                self.check_meet(self.tree.states[new : new + 1, :2])
            if np.hypot(*(self.tree.states[new, :2] - self.goal)) <= self.config.goal_tolerance:
                self.goal_node = new
        assert self.sampler is not None
        self.sampler.record_growth(self.tree.states[new, :2] if new >= 0 else None)

    def _root_xy(self) -> tuple[np.ndarray, ...]:
        """``(x, y)`` of the root-tree nodes below the horizon depth, then of all of them."""
        st = self.tree.states
        below = self.tree.depths < self.config.horizon_steps
        return st[below, 0], st[below, 1], st[:, 0].copy(), st[:, 1].copy()

    def _root_is_closest(self, xy: np.ndarray, root: tuple[np.ndarray, ...] | None = None) -> bool:
        """``findClosestTree``: True when the root tree's nearest node (below the horizon depth) is
        at least as close as any sub-tree's (``root``: :meth:`_root_xy` of the tree as it is)."""
        assert self.forest is not None
        _, d_sub = self.forest.nearest(xy)
        x, y = (root or self._root_xy())[:2]
        d = np.hypot(x - xy[0], y - xy[1])
        return (float(d.min()) if d.size else np.inf) <= d_sub

    def check_meet(self, root_xy: np.ndarray) -> None:
        assert self.forest is not None and self.guide is not None
        _, node = self.forest.meet(root_xy)
        if node >= 0:
            self.guide.start(node)

    def _meet_from_subtree(self, sub: int, root: tuple[np.ndarray, ...] | None = None) -> None:
        """``Meet`` tested from a new sub-tree node against the root tree (``root``: :meth:`_root_xy`)."""
        assert self.forest is not None and self.guide is not None
        p = self.forest.positions[sub]
        x, y = (root or self._root_xy())[2:]
        d = np.hypot(x - p[0], y - p[1])
        if float(d.min()) <= self.forest.meet_radius:
            self.guide.start(sub)

    def extend(self, x_rand: np.ndarray) -> int:
        """Risk-RRT Extend toward ``x_rand`` ``(2,)`` metres; returns the new node or -1: :meth:`extend_many`
        of one target, with the single row's bookkeeping done directly (the same node)."""
        tree = self.tree
        if tree.full:
            return -1
        target = np.asarray(x_rand, float).reshape(1, 2)
        i = int(self._nearest(target)[0])
        if i < 0:
            return -1
        controls, ends, ok, risk, static = self.candidates(i)  # (K, ...)
        gap = np.hypot(ends[:, 0] - target[0, 0], ends[:, 1] - target[0, 1])
        kids = np.flatnonzero(tree.parents == i)
        if kids.size:  # the parent keeps one child per control
            ok = ok & ~(np.abs(controls - tree.controls[kids][:, None, :]).max(axis=2) < 1e-9).any(axis=0)
        gap[~ok] = np.inf
        k = int(np.argmin(gap))
        if not np.isfinite(gap[k]):
            self._candidates.mark_dead(i)
            return -1
        return tree.add(i, ends[k], controls[k], float(risk[k]), float(static[k]))

    def extend_many(self, targets: np.ndarray) -> np.ndarray:
        """Risk-RRT Extend toward each of ``targets`` ``(b, 2)`` metres, vectorised over them.

        Per target: the node of least eq.-5 cost (below the horizon depth); every control of the
        set reachable from its control (``RobotModel.control_set``) propagated one ``dt`` along the
        exact arc; candidates rejected when an arc pose comes closer to an obstacle than the robot
        radius + ``clearance_margin``, when braking straight ahead at ``a_max`` is not free
        (``braking_check``), when ``P_collision`` at the child's timestamp exceeds
        ``max(risk_threshold, P_static of the parent)``, or when the parent already has a child with
        that control (also within the batch); the candidate ending nearest to the target is added
        (the first control of the set among equally near ones).

        Returns:
            ``(b,)`` int64 new node indices, -1 where nothing was added.
        """
        tree = self.tree
        b = targets.shape[0]
        out = np.full(b, -1, dtype=np.int64)
        if tree.full:
            return out
        parent = self._nearest(targets)
        live = parent >= 0
        if not live.any():
            return out
        idx = np.flatnonzero(live)
        parent = parent[idx]
        controls, ends, ok, risk_full, static_full = self._checked(parent)  # (b', K, ...)
        gap = np.hypot(ends[..., 0] - targets[idx, 0, None], ends[..., 1] - targets[idx, 1, None])
        gap[~ok | self._used_controls(parent, controls)] = np.inf
        best = np.argmin(gap, axis=1)  # the first of the nearest: a stable sort's first
        adds = np.isfinite(gap[np.arange(idx.size), best])
        self._candidates.mark_dead(parent[~adds])
        rows = np.flatnonzero(adds)  # rows that add a node
        repeated = len(set(parent[rows].tolist())) < rows.size
        added: dict[int, list[np.ndarray]] = {}  # controls given to a parent earlier in this batch
        for j in rows.tolist():
            i, k = int(parent[j]), int(best[j])
            if repeated and i in added:
                row = gap[j].copy()
                for c in added[i]:
                    row[np.abs(controls[j] - c).max(axis=1) < 1e-9] = np.inf
                k = int(np.argmin(row))
                if not np.isfinite(row[k]):
                    self._candidates.mark_dead(i)
                    continue
            if repeated:
                added.setdefault(i, []).append(controls[j, k])
            out[idx[j]] = tree.add(i, ends[j, k], controls[j, k], float(risk_full[j, k]), float(static_full[j, k]))
        return out

    def _nearest(self, targets: np.ndarray) -> np.ndarray:
        """``(b,)`` the node of least eq.-5 cost (:func:`plugin.world.risk.transition_cost`) to each
        of ``targets`` ``(b, 2)`` among the nodes below the horizon depth, not dead
        (:class:`CandidateStore`) while nobody is predicted (the first such node among equal
        costs), -1 where there is none. Among people dead nodes stay eligible: passing over them
        gained nothing there and lost runs in the densest recorded crowds (docs/planners.md)."""
        cfg, tree, store = self.config, self.tree, self._candidates
        eligible = tree.depths < cfg.horizon_steps
        if self.means.shape[0] == 0 and store.valid_for(tree.version, self.means, self.sigmas):
            dead = store.dead_mask(tree.size)
            eligible[: dead.shape[0]] &= ~dead
        return least_cost_nodes(tree.states, eligible, targets, cfg.w_dist, cfg.w_angle)

    def _checked(self, nodes: np.ndarray) -> list[np.ndarray]:
        """Extend's candidates of ``nodes`` ``(b,)``: controls ``(b, K, 2)``, end poses ``(b, K, 3)``,
        ok, ``P_collision`` and ``P_static`` ``(b, K)`` (:meth:`MotionChecker.check_motions`), each
        node checked once while it and the prediction stay the same (:class:`CandidateStore`)."""
        tree, store = self.tree, self._candidates
        store.start(tree.version, self.means, self.sigmas)
        todo = store.missing(nodes, tree.size)
        if todo.size:
            motions = self.checker.motions.gather(tree.controls[todo])
            checked = self.checker.check_motions(
                tree.states[todo],
                tree.depths[todo],
                tree.static_risks[todo],
                tree.controls[todo, 0],
                motions,
                self.means,
                self.sigmas,
            )
            store.put(todo, motions.controls, *checked)
        return store.get(nodes)

    def candidates(self, node: int) -> list[np.ndarray]:
        """:meth:`_checked` of one node: its rows ``(K, ...)`` (views into the store: read only)."""
        store = self._candidates
        store.start(self.tree.version, self.means, self.sigmas)
        if node >= store.done.shape[0] or not store.done[node]:
            self._checked(np.array([node], dtype=np.int64))
        return [arr[node] for arr in store.arrays]

    def _used_controls(self, parent: np.ndarray, controls: np.ndarray) -> np.ndarray:
        """``(b, K)`` bool: control ``k`` of row ``j`` (``controls`` ``(b, K, 2)``) is within 1e-9 of
        the control of a child that ``parent[j]`` already has."""
        tree = self.tree
        rows, kids = np.nonzero(tree.parents[None, :] == parent[:, None])
        used = np.zeros(controls.shape[:2], dtype=bool)
        if rows.size:
            hit = np.abs(controls[rows] - tree.controls[kids][:, None, :]).max(axis=2) < 1e-9
            np.logical_or.at(used, rows, hit)
        return used

    def control_set(self, control: np.ndarray) -> np.ndarray:
        """``RobotModel.control_set`` of one control, memoised (controls repeat across nodes)."""
        key = (float(control[0]), float(control[1]))
        out = self._control_cache.get(key)
        if out is None:
            if len(self._control_cache) > 4096:
                self._control_cache.clear()
            out = self.robot.control_set(key[0], key[1], self.config.dt)
            self._control_cache[key] = out
        return out
