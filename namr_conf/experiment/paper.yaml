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
