# Multi-Risk-RRT: + random sub-trees that grow, merge and seed (Algorithms 3-4)
# (plugin.planners.config.MultiRiskRRTConfig).
# Each file holds only what it adds to the file in its defaults list (Hydra composition).
defaults:
  - _subtrees
  - _self_
name: multi_risk_rrt  # planner name (must match the registry name)
goal_bias: 0.0  # probability of sampling the goal itself [0, 1]
connect_radius: 0.6  # a sample is near a sub-tree node this close (free segment), m [0.001, 100]
