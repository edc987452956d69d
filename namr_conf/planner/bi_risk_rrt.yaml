# Bi-Risk-RRT: + a goal tree in position space that guides the root tree once they meet
# (plugin.planners.config.BiRiskRRTConfig).
# Each file holds only what it adds to the file in its defaults list (Hydra composition).
defaults:
  - _subtrees
  - _self_
name: bi_risk_rrt  # planner name (must match the registry name)
goal_tree_step: 0.5  # RRT step of the goal tree, m [0.001, 100]
