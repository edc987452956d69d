"""NAMR-RRT: Multi-Risk-RRT + neural adaptive guiding (paper Algorithm 2).

What it adds to :mod:`plugin.planners.multi_risk_rrt` (and how it differs from NMR-RRT): the
sampler slot holds a :class:`plugin.guidance.neural.AdaptiveNeuralGuide`: the region is sampled
with probability ``bias``, which starts at 1 and decays (``bias_decay`` per stalled growth
iteration after ``bias_patience``, floored at ``bias_floor``) while the root tree makes no
progress toward the waypoints; when the robot comes within ``delta`` of a waypoint (or strays
``stray_radius`` from the waypoint path) the bias resets to 1 and netInfer runs again from the
robot's position, asynchronously, so the region follows the robot. While the crowd prediction is
empty, region samples come from the region ahead of the tree (``region_window``, issue 24), and
a tree stalled ``stall_reinfer`` iterations asks the network again from the robot.
"""

from __future__ import annotations

from plugin.guidance.neural import AdaptiveNeuralGuide
from plugin.interfaces import PositionSampler
from plugin.planners.config import NAMRRRTConfig
from plugin.planners.nmr_rrt import NeuralPlanner

__all__ = ["NAMRRRT"]


class NAMRRRT(NeuralPlanner):
    """NAMR-RRT: :class:`MultiRiskRRT` with the adaptive neural guide in the sampler slot."""

    config_class = NAMRRRTConfig
    config: NAMRRRTConfig

    def observe_people(self, count: int) -> None:
        """The guide focuses on the region ahead (``region_window``) only while nobody is predicted."""
        if isinstance(self.guidance, AdaptiveNeuralGuide):
            self.guidance.people = count

    def make_base_sampler(self) -> PositionSampler:
        cfg = self.config
        return AdaptiveNeuralGuide(
            self.heuristic,
            self._uniform,
            self.goal,
            cfg.region_jitter,
            decay=cfg.bias_decay,
            floor=cfg.bias_floor,
            patience=cfg.bias_patience,
            delta=cfg.delta,
            waypoint_radius=cfg.waypoint_radius,
            stray_radius=cfg.stray_radius,
            reach=self.robot.v_max * cfg.horizon_steps * cfg.dt,
            window=cfg.region_window,
            stall_reinfer=cfg.stall_reinfer,
        )
