# Recorded-2: about 12 real pedestrians in view on average: a window of one ETH/UCY recording (or a
# subset of its walkers) placed on the map (bench.placement.place_recorded_crowd; docs/crowds.md,
# "Recorded crowds"). The recordings are not shipped: every ETH/UCY-format *.txt file (tab- or
# space-separated 'frame id x y', metres) of the folder named by $NAMR_ETHUCY_DIR (or data_dir) is used.
#   NAMR_ETHUCY_DIR=/data/ethucy python -m bench 'crowds=[recorded1,recorded2,recorded3]'
# (the names need no entry; these are the defaults, bench.placement.RECORDED_DEFAULTS). To change a
# setting: python -m bench +crowd@crowd_configs.recorded2=recorded2 crowd_configs.recorded2.window_s=60 ...
# Run i of a cell has the same crowd for every planner (drawn from the run's crowd seed).
kind: recorded
people: 12              # target mean number of people in view over the window (after leaving out, below)
data_dir: null          # folder of the ETH/UCY *.txt files; null = the environment variable NAMR_ETHUCY_DIR
time_scales:            # per file stem, factor on the file's time: biwi_eth was resampled from 6- to 10-frame
  biwi_eth: 1.6666667   #   steps (10/6), so at 0.4 s per step its people walk 10/6 too fast (its README); others: 1
seconds_per_frame: 0.04 # frame ids step 10 per 0.4 s
window_s: 120.0         # seconds of one recording per run (the whole recording when it is shorter)
window_step_s: 2.0      # candidate windows start every this many seconds
duration: 730.0         # the window repeats (every window + one frame step, new ids each time) up to this many s
extent_quantile: 0.01   # the scene's walked area: the 1 % and 99 % quantiles of its positions per axis
max_scale: 1.0          # scale = min(max_scale, fit of the walked area into the free cells' bounding box): 1 keeps real speeds
keep_clear_m: 1.0       # a stretch present at t = 0 within this many metres of the start or goal is left out
rotate: true            # the seed rotates the scene by 0, 90, 180 or 270 degrees
mirror: true            # the seed mirrors the scene (x -> -x) half of the time
attempts: 16            # seed draws of (file, window, rotation, mirror, place) tried for one with >= people in view
obstacles: detour       # detour: a walker whose path crosses an obstacle walks round it (bench.detours); cut: left out there
lead_in_s: 30.0         # a stretch starting after t = 0 walks in along its first heading from a wall, the map edge or t = 0, up to this many s (0: none)
react_to_robot: false   # true: walkers wait while the robot stands on their path of the next 1.5 s (bench.yielding), up to 5 s
