# python -m bench [key=value ...]   (bench.run_benchmark(cfg); bench/cli.py)
# Defaults are the paper's 300 px sweep: 5 planners x 3 maps x 4 crowds x 100 runs.
# Named sweeps: experiment=demo (a few runs, minutes), experiment=paper (full scale incl. sizes).
defaults:
  - map@map_configs.map1: map1
  - map@map_configs.map2: map2
  - map@map_configs.map3: map3
  - crowd@crowd_configs.static: static
  - crowd@crowd_configs.dynamic1: dynamic1
  - crowd@crowd_configs.dynamic2: dynamic2
  - crowd@crowd_configs.dynamic3: dynamic3
  - planner@planner_configs.risk_rrt: risk_rrt
  - planner@planner_configs.bi_risk_rrt: bi_risk_rrt
  - planner@planner_configs.multi_risk_rrt: multi_risk_rrt
  - planner@planner_configs.nmr_rrt: nmr_rrt
  - planner@planner_configs.namr_rrt: namr_rrt
  - _self_
  - experiment: null
  - override hydra/job_logging: stdout   # the report is the record: Hydra writes no files

planners: [risk_rrt, bi_risk_rrt, multi_risk_rrt, nmr_rrt, namr_rrt]
maps: [map1, map2, map3]        # names of map_configs (conf/map)
sizes: [300]                    # px per side; the paper also runs 500, 600, 700
crowds: [static, dynamic1, dynamic2, dynamic3]   # names of crowd_configs (conf/crowd)
runs: 100                       # runs per cell (the paper: 100)
seed: 0
budget: iterations              # iterations (deterministic, default) | time (wall clock per cycle)
max_time: 720.0                 # simulated seconds before a run is a timeout (the paper: 720)
workers: 0                      # worker processes; 0 = all CPU cores, 1 = in-process
executor: local                 # local (worker processes here) | ray (Ray workers on a cluster: pip install '.[cluster]')
ray_address: null               # executor=ray: null = $RAY_ADDRESS if set, else a local cluster of `workers` CPUs; or host:6379
out_dir: outputs/bench          # results.jsonl, summary.csv, report.md, pictures/ (git-ignored)
resume: true                    # skip runs already in out_dir/results.jsonl
progress: true
title: NAMR-RRT benchmark
mode: closed_loop               # closed_loop (episodes among people) | oneshot (one plan from a standing start until the tree
                                #   first reaches the goal region, no motion, no people: planning efficiency; crowds ignored)
oneshot_iterations: 20000       # mode=oneshot: growth iterations before a run counts as unsolved

robot: {}                       # plugin.world.robot.RobotModel fields (default: the paper's 0.45 m robot)
sim: {}                         # bench.sim.SimConfig fields: pedestrian_radius, footprint, substep_m, max_substep_s, record_every,
                                #   rest_speed (0.1 m/s), short_view_s (1 s), near_gap (0.5 m), continue_after_contact (false)
prediction: {}                  # plugin.world.crowd.CrowdConfig fields of the planners' predictor: sigma0, sigma_growth, window, ...

heuristic:
  kind: onnx                    # onnx | standin (shortest-path band, no network) | auto (onnx if the file exists)
  model_path: shipped:namr_pointnet2.onnx   # shipped:<name> = a network in plugin/models (checkpoints/*.onnx); or a path
  threshold: null               # null = the model's metadata threshold
  max_iter: 5                   # network passes per netInfer (iterative re-inference)
  link_radius_px: 20.0          # longest BFS link between region points, px at the training size (15 before 2026-12-15)
  relaxed_threshold: 0.3        # retry a pass that does not connect with the points above this lower threshold (no network call); null = no retry (the paper)
  threads: 1                    # onnxruntime threads per worker
  standin_band_m: 0.54
  robot_clearance: false        # true: the network sees the map where the robot's disc fits (no waypoint through a gap it cannot pass); false: the paper. docs/results/robot_clearance

pictures:
  bars: true                    # success / time / length bar charts (Figs. 8-10)
  trajectories: true            # all planners' trajectories per map and crowd (Fig. 6)
  snapshots: true               # NAMR-RRT search snapshots (Fig. 4), by re-running one episode
  video: false                  # MP4 of that episode
  run: 0                        # which run the trajectory / snapshot pictures show
  snapshot_planner: namr_rrt
  snapshot_count: 6
  scale: 2                      # image px per map cell

hydra:
  run:
    dir: .
  output_subdir: null
  job:
    chdir: false
