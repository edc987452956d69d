# @package _global_
# make demo: a quick look (27 s on 2 cores, measured on a fresh clone 2026-12-23): all five planners on Map-1 (300 px)
# with the Dynamic-1 crowd, 2 runs each, the shipped ONNX checkpoint (the stand-in heuristic if
# it is missing; the report says which ran), table and pictures in outputs/demo.
planners: [risk_rrt, bi_risk_rrt, multi_risk_rrt, nmr_rrt, namr_rrt]
maps: [map1]
sizes: [300]
crowds: [dynamic1]
runs: 2
max_time: 90.0                  # a demo: the 720 s limit of the paper is in bench.yaml
out_dir: outputs/demo
resume: false
title: NAMR-RRT demo (Map-1, Dynamic-1, 2 runs per planner)
heuristic:
  kind: auto
pictures:
  video: false
