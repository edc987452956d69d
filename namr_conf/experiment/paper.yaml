# @package _global_
# The paper's full sweep (Section V): 5 planners x 3 maps x 4 crowds x 100 runs at 300 px, plus
# the size sweep at 500 / 600 / 700 px (same structure scaled, resolution 0.054 m/px), 720 s
# limit, deterministic budget. Days of CPU time: see docs/benchmark.md for measured rates.
planners: [risk_rrt, bi_risk_rrt, multi_risk_rrt, nmr_rrt, namr_rrt]
maps: [map1, map2, map3]
sizes: [300, 500, 600, 700]
crowds: [static, dynamic1, dynamic2, dynamic3]
runs: 100
max_time: 720.0
budget: iterations
out_dir: runs/paper
resume: true
title: NAMR-RRT benchmark (paper scale)
heuristic:
  kind: onnx
  robot_clearance: false        # the paper's netInfer sees the whole free map (the default too)
# The paper's planners as the paper describes them: branch ends ranked by eq. 5 (Euclidean distance
# and orientation to the goal), not by the product default's shortest path in the inflated map, and
# no turn-in-place rule. The product defaults (geodesic selection, turn in place) are what
# `python -m bench` runs; both are reported (docs/benchmark.md).
planner_configs:
  risk_rrt: {selection: euclidean, turn_in_place: false}
  bi_risk_rrt: {selection: euclidean, turn_in_place: false}
  multi_risk_rrt: {selection: euclidean, turn_in_place: false}
  nmr_rrt: {selection: euclidean, turn_in_place: false}
  namr_rrt: {selection: euclidean, turn_in_place: false}
