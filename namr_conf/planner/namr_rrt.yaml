# NAMR-RRT: + neural adaptive guiding (bias decay / reset, asynchronous re-inference)
# (plugin.planners.config.NAMRRRTConfig).
# Each file holds only what it adds to the file in its defaults list (Hydra composition).
defaults:
  - _neural
  - _self_
name: namr_rrt  # planner name (must match the registry name)
bias_decay: 0.98  # decayBias factor per stalled growth iteration [1e-06, 1]
bias_floor: 0.2  # lowest bias [0, 1]
bias_patience: 30  # stalled growth iterations tolerated before decaying [0, 1e+06]
delta: 0.5  # robot within delta of a waypoint: bias 1 and re-inference, m [0.001, 100]
waypoint_radius: 0.4  # a root node this close to a waypoint ahead is progress, m [0.001, 100]
stray_radius: 1.0  # robot this far from the waypoint path: bias 1 and re-inference, m [0.001, 1e+06]
region_window: 2  # while nobody is predicted, region samples: points at the next this many waypoints past the farthest the tree reaches (0: all) [0, 10000]
stall_reinfer: 2000  # while nobody is predicted, this many growth iterations without progress: netInfer again from the robot (0: never) [0, 1e+06]
