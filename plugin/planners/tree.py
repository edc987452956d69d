"""The time-based tree of Risk-RRT (paper Sec. III-B), stored in growable numpy arrays.

Every node holds the robot state ``(x, y, theta)`` (metres, radians), the control ``(v, w)``
(m/s, rad/s) that led to it from its parent, the parent index, the depth ``N`` (root = 0), the
collision probability ``P_collision`` at its timestamp ``t = t0 + N * dt`` and the survival
probability of its branch, ``prod (1 - P_collision)`` over the nodes below the root down to it
(the root, where the robot already is, has survival 1).

Storage is structure-of-arrays, never one Python object per node, so nearest-node queries (paper
eq. 5), risk re-evaluation and pruning are vectorised. Invariant: ``parent[i] < i`` for every
non-root node (nodes are appended after their parents and compaction keeps the order), which lets
subtree operations walk the tree one depth level at a time. Nearest-node queries use the eq. 5
cost of :func:`plugin.world.risk.transition_cost`.
"""

from __future__ import annotations

import numpy as np

from plugin.world.risk import transition_cost

__all__ = ["TimeTree"]


class TimeTree:
    """A time-based tree in growable structure-of-arrays storage.

    Args:
        dt: time between a node and its children, seconds (> 0).
        max_nodes: hard cap on the number of nodes; :meth:`add` refuses beyond it.

    Attributes (views of the first :attr:`size` rows; do not keep them across :meth:`add`):
        states: ``(n, 3)`` float64 ``(x, y, theta)``.
        controls: ``(n, 2)`` float64 ``(v, w)`` applied from the parent (root: the current control).
        parents: ``(n,)`` int64, ``-1`` for the root.
        depths: ``(n,)`` int64, root 0.
        risks: ``(n,)`` float64 ``P_collision`` at the node's timestamp, in [0, 1].
        static_risks: ``(n,)`` float64 its ``P_static`` part, in [0, 1].
        survival: ``(n,)`` float64 branch survival probability, in [0, 1].
        t0: timestamp of the root, seconds.
        version: incremented by every change of existing nodes (:meth:`reset`, :meth:`keep` and
            so :meth:`reroot` / :meth:`prune`, :meth:`set_risks`), not by :meth:`add`: results
            computed from node ``i`` stay valid while it is unchanged.
    """

    def __init__(self, dt: float, max_nodes: int = 4000) -> None:
        if not np.isfinite(dt) or dt <= 0:
            raise ValueError(f"dt must be a positive finite number of seconds, got {dt}")
        if max_nodes < 1:
            raise ValueError(f"max_nodes must be >= 1, got {max_nodes}")
        self.dt = float(dt)
        self.max_nodes = int(max_nodes)
        cap = min(256, self.max_nodes)
        self._states = np.zeros((cap, 3))
        self._controls = np.zeros((cap, 2))
        self._parents = np.full(cap, -1, dtype=np.int64)
        self._depths = np.zeros(cap, dtype=np.int64)
        self._risks = np.zeros(cap)
        self._static = np.zeros(cap)
        self._survival = np.ones(cap)
        self._n = 0
        self.t0 = 0.0
        self.version = 0

    # ------------------------------------------------------------------ views
    @property
    def size(self) -> int:
        """Number of nodes."""
        return self._n

    def __len__(self) -> int:
        return self._n

    @property
    def states(self) -> np.ndarray:
        return self._states[: self._n]

    @property
    def controls(self) -> np.ndarray:
        return self._controls[: self._n]

    @property
    def parents(self) -> np.ndarray:
        return self._parents[: self._n]

    @property
    def depths(self) -> np.ndarray:
        return self._depths[: self._n]

    @property
    def risks(self) -> np.ndarray:
        return self._risks[: self._n]

    @property
    def static_risks(self) -> np.ndarray:
        return self._static[: self._n]

    @property
    def survival(self) -> np.ndarray:
        return self._survival[: self._n]

    @property
    def full(self) -> bool:
        """True when :meth:`add` would refuse (``size == max_nodes``)."""
        return self._n >= self.max_nodes

    def times(self) -> np.ndarray:
        """``(n,)`` float64 node timestamps ``t0 + N * dt``, seconds."""
        return self.t0 + self.depths * self.dt

    # ------------------------------------------------------------- mutation
    def reset(
        self, state: np.ndarray, control: np.ndarray, t0: float, risk: float = 0.0, static_risk: float = 0.0
    ) -> None:
        """Drop every node and make a root at ``state`` (``(3,)``) with current ``control`` (``(2,)``)."""
        self._n = 0
        self.t0 = float(t0)
        self.version += 1
        self._append(np.asarray(state, float), np.asarray(control, float), -1, 0, risk, static_risk, 1.0)

    def add(self, parent: int, state: np.ndarray, control: np.ndarray, risk: float, static_risk: float = 0.0) -> int:
        """Append a child of ``parent`` with ``P_collision`` ``risk`` (of which ``P_static`` is
        ``static_risk``); returns its index, or -1 when the tree is full."""
        if self._n >= self.max_nodes:
            return -1
        if not 0 <= parent < self._n:
            raise IndexError(f"parent {parent} out of range for a tree of {self._n} nodes")
        surv = self._survival[parent] * (1.0 - risk)
        return self._append(state, control, parent, self._depths[parent] + 1, risk, static_risk, surv)

    def _append(
        self,
        state: np.ndarray,
        control: np.ndarray,
        parent: int,
        depth: int,
        risk: float,
        static_risk: float,
        surv: float,
    ) -> int:
        if self._n == self._states.shape[0]:
            self._grow(min(self.max_nodes, 2 * self._n))
        i = self._n
        self._states[i] = state
        self._controls[i] = control
        self._parents[i] = parent
        self._depths[i] = depth
        self._risks[i] = risk
        self._static[i] = static_risk
        self._survival[i] = surv
        self._n += 1
        return i

    def _grow(self, cap: int) -> None:
        n = self._n
        for name in ("_states", "_controls", "_parents", "_depths", "_risks", "_static", "_survival"):
            old = getattr(self, name)
            new = np.empty((cap,) + old.shape[1:], dtype=old.dtype)
            new[:n] = old[:n]
            setattr(self, name, new)

    def set_risks(self, risks: np.ndarray, static_risks: np.ndarray | None = None) -> None:
        """Replace every node's risk (``(n,)`` in [0, 1]; optionally its static part) and recompute
        branch survival."""
        risks = np.asarray(risks, dtype=float)
        self.version += 1
        if risks.shape != (self._n,):
            raise ValueError(f"risks must have shape ({self._n},), got {risks.shape}")
        if static_risks is not None:
            static_risks = np.asarray(static_risks, dtype=float)
            if static_risks.shape != (self._n,):
                raise ValueError(f"static_risks must have shape ({self._n},), got {static_risks.shape}")
            self._static[: self._n] = static_risks
        self._risks[: self._n] = risks
        surv = self._survival[: self._n]
        surv[0] = 1.0  # the root is where the robot already is
        depths = self.depths
        parents = self.parents
        for d in range(1, int(depths.max(initial=0)) + 1):
            sel = np.flatnonzero(depths == d)
            surv[sel] = surv[parents[sel]] * (1.0 - risks[sel])

    def subtree_mask(self, roots: np.ndarray) -> np.ndarray:
        """``(n,)`` bool: True for the nodes in ``roots`` (indices or an ``(n,)`` bool mask) and all their descendants."""
        roots = np.asarray(roots)
        if roots.dtype == bool:
            mask = roots.copy()
        else:
            mask = np.zeros(self._n, dtype=bool)
            mask[roots] = True
        depths = self.depths
        parents = self.parents
        dmin = int(depths[mask].min(initial=0))
        for d in range(dmin + 1, int(depths.max(initial=0)) + 1):
            sel = np.flatnonzero(depths == d)
            mask[sel] |= mask[parents[sel]]
        return mask

    def keep(self, mask: np.ndarray) -> np.ndarray:
        """Compact the tree to the nodes in ``mask`` (``(n,)`` bool, closed under "parent of").

        The first kept node becomes the root (its parent is set to -1, depths are shifted so that it
        has depth 0; ``t0`` is left to the caller). Returns ``(n_old,)`` int64 mapping old index ->
        new index (-1 for dropped nodes).
        """
        mask = np.asarray(mask, dtype=bool)
        if mask.shape != (self._n,):
            raise ValueError(f"mask must have shape ({self._n},), got {mask.shape}")
        idx = np.flatnonzero(mask)
        self.version += 1
        remap = np.full(self._n, -1, dtype=np.int64)
        remap[idx] = np.arange(idx.size)
        if idx.size == 0:
            self._n = 0
            return remap
        par = self._parents[idx]
        newpar = np.where(par >= 0, remap[np.maximum(par, 0)], -1)
        newpar[0] = -1
        if np.any(newpar[1:] < 0):
            raise ValueError("mask is not closed under 'parent of': a kept node lost its parent")
        d0 = self._depths[idx[0]]
        for name in ("_states", "_controls", "_risks", "_static", "_survival"):
            arr = getattr(self, name)
            arr[: idx.size] = arr[idx]
        self._depths[: idx.size] = self._depths[idx] - d0
        self._parents[: idx.size] = newpar
        self._n = idx.size
        return remap

    def reroot(self, node: int, t0: float) -> np.ndarray:
        """Make ``node`` the root, drop every node outside its subtree, set the root time ``t0``.

        Survival is recomputed from the new root (the executed past no longer counts). Returns the
        old -> new index map (see :meth:`keep`).
        """
        if not 0 <= node < self._n:
            raise IndexError(f"node {node} out of range for a tree of {self._n} nodes")
        remap = self.keep(self.subtree_mask(np.array([node])))
        self.t0 = float(t0)
        self.set_risks(self.risks.copy())
        return remap

    def prune(self, invalid: np.ndarray) -> int:
        """Remove the nodes flagged in ``invalid`` (``(n,)`` bool) with their subtrees; the root stays.

        Returns the number of nodes removed.
        """
        invalid = np.asarray(invalid, dtype=bool).copy()
        if invalid.shape != (self._n,):
            raise ValueError(f"invalid must have shape ({self._n},), got {invalid.shape}")
        invalid[0] = False
        if not invalid.any():
            return 0
        drop = self.subtree_mask(invalid)
        n_old = self._n
        self.keep(~drop)
        return n_old - self._n

    # --------------------------------------------------------------- queries
    def nearest(self, target_xy: np.ndarray, w_dist: float, w_angle: float, max_depth: int | None = None) -> int:
        """Index of the node of least eq.-5 cost to ``target_xy``; -1 when none is eligible.

        Nodes at ``depth >= max_depth`` (the prediction horizon) are not eligible.
        """
        cost = transition_cost(self.states, np.asarray(target_xy, float), w_dist, w_angle)
        if max_depth is not None:
            cost = np.where(self.depths < max_depth, cost, np.inf)
        i = int(np.argmin(cost))
        return i if np.isfinite(cost[i]) else -1

    def children(self, node: int) -> np.ndarray:
        """Indices of the children of ``node``."""
        return np.flatnonzero(self.parents == node)

    def path(self, node: int) -> np.ndarray:
        """``(N + 1,)`` int64 node indices from the root to ``node``."""
        out = [node]
        p = int(self._parents[node])
        while p >= 0:
            out.append(p)
            p = int(self._parents[p])
        return np.array(out[::-1], dtype=np.int64)
