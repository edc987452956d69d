# Replay-3: the 20 replayed pedestrians that were Dynamic-3 before the social force model
# (bench.replay.synthetic_crowd; bit-identical for the same seed): constant speeds along polyline
# routes, through each other, instant starts, stops and turns; they never react to the robot.
#   python -m bench 'crowds=[replay3]'   (built-in names need no entry; this file documents the settings)
kind: builtin
name: replay3
spec: {}          # bench.replay.CrowdSpec overrides, e.g. {speed_range: [0.5, 1.0]}
