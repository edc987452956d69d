# NMR-RRT: + a neural region inferred once at reset, sampled with a fixed bias
# (plugin.planners.config.NMRRRTConfig).
# Each file holds only what it adds to the file in its defaults list (Hydra composition).
defaults:
  - _neural
  - _self_
name: nmr_rrt  # planner name (must match the registry name)
region_bias: 0.5  # probability of sampling the region (fixed) [0, 1]
