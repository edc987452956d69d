# Data stage: `python -m datagen [field=value ...]` (docs/datagen.md). Pixels unless stated.
# Defaults reproduce the paper's dataset: 10000 random 300x300 maps, A* with 1 px steps and 3 px
# clearance, 2048-point clouds, label 1 within 10 px of the path.

seed: 0                 # sample i is a pure function of (seed, i)
num_maps: 10000         # samples in the dataset
map_size: 300           # map side H = W, px
num_points: 2048        # points per cloud, >= 2 (point 0 = start, point 1 = goal)
clearance: 3.0          # A* blocks cells whose distance to the nearest obstacle is <= this (0 = plain grid)
label_radius: 10.0      # label 1 when a point is within this distance of an A* path cell

maps:                   # NIRRT*-style random maps; sizes in px at reference_size, scaled by map_size / reference_size
  reference_size: 224
  num_rects: [8, 12]    # inclusive range of the rectangle count (counts do not scale)
  num_circles: [8, 12]
  rect_side: [16, 24]   # rectangle width and height, drawn independently
  circle_diameter: [16, 24]
  min_start_goal_dist: 90   # Euclidean start-goal distance (120 px at 300 px)
  max_draws: 100        # maps drawn per sample before giving up (a draw without a path is redrawn)

# families: a config group (conf/families/): paper (default: random maps only), mixed (the
# shipped network's training mix; offices held out), offices, all. Weights need not sum to 1:
# `families=mixed families.maze=0.3`. Family names and what they draw: datagen/families.py.

splits:                 # contiguous index blocks; fractions sum to 1
  train: 0.8
  val: 0.1
  test: 0.1

out_dir: data/dataset   # relative to the directory you run from
num_shards: 10          # shard files the dataset is split into (the unit of resume)
shard: null             # null = all shards; an int or a list ([0,3]) = only those (job arrays)
merge: false            # true = only build dataset.h5 from the shards present
compression: gzip       # maps, points, labels, path: gzip | lzf | none
compression_level: 1    # gzip level 0-9 (1: 2.7 kB per 300 px map at 0.3 ms; 4: 2.1 kB at 0.65 ms)
workers: null           # worker processes; null = every core (executor=ray: the local cluster's CPUs)
executor: local         # local (a process pool here) | ray (one Ray task per shard; $RAY_ADDRESS or a local cluster)
chunksize: 8            # samples per task sent to a worker
progress: true          # tqdm progress bar

hydra:                  # no outputs/ clutter: run in the current directory, log to stdout only
  run:
    dir: .
  output_subdir: null
  job:
    chdir: false

defaults:
  - _self_
  - families: paper
  - override hydra/job_logging: stdout
