# Replay-2: the 12 replayed pedestrians that were Dynamic-2 before the social force model
# (bench.replay.synthetic_crowd; bit-identical for the same seed): constant speeds along polyline
# routes, through each other, instant starts, stops and turns; they never react to the robot.
#   python -m bench 'crowds=[replay2]'   (built-in names need no entry; this file documents the settings)
kind: builtin
name: replay2
spec: {}          # bench.replay.CrowdSpec overrides, e.g. {speed_range: [0.5, 1.0]}
