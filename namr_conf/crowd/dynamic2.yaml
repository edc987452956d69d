# Dynamic-2: 12 pedestrians of the social force model (bench.pedestrians; docs/crowds.md) walking
# between anchors of free space: they avoid each other and the walls, with inertia. Run i of a cell
# has the same crowd for every planner.
kind: builtin
name: dynamic2
react_to_robot: false   # true: people treat the robot as one more person (simulated online, per episode)
spec: {}                # bench.pedestrians.SocialForceSpec overrides, e.g. {speed_mean: 1.2, pause_range: [0, 5]}
