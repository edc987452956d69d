# Shared neural-region fields; not a planner: composed by nmr_rrt and namr_rrt
# (plugin.planners.config.NeuralConfig).
# Each file holds only what it adds to the file in its defaults list (Hydra composition).
defaults:
  - multi_risk_rrt
  - _self_
region_jitter: 0.05  # std of the noise added to a region point, m [0, 10]
