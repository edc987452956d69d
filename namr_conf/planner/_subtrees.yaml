# Shared sub-tree fields (Meet and subTreeSample, Algorithm 4); not a planner: composed by
# bi_risk_rrt and multi_risk_rrt (plugin.planners.config.SubTreeConfig).
# Each file holds only what it adds to the file in its defaults list (Hydra composition).
defaults:
  - risk_rrt
  - _self_
meet_radius: 0.3  # root tree meets a sub-tree node this close, m [0.001, 100]
reach_radius: 0.25  # a guidance target counts as reached this close, m [0.001, 100]
omega: 5  # Extend tries per node of the goal sub-tree path (Algorithm 4) [1, 10000]
max_subtree_nodes: 1500  # cap on sub-tree nodes (all sub-trees) [1, 1e+06]
