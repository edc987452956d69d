# Risk-RRT (Fulgenzi et al.): the time-based root tree, uniform sampling with goal bias; the base of
# every planner config. Mirrors plugin.planners.config.RiskRRTConfig (units: s, m, rad; [range]).
# Each file holds only what it adds to the file in its defaults list (Hydra composition).
name: risk_rrt  # planner name (must match the registry name)
dt: 0.2  # time between tree levels = control period, s [0.001, 10]
horizon_steps: 30  # N: deepest tree level; the crowd is predicted to now + N*dt [1, 1000]
max_nodes: 3000  # cap on root-tree nodes [2, 1e+06]
budget: iterations  # per-cycle growth budget kind {iterations, time}
iterations_per_cycle: 150  # growth iterations per step (budget=iterations) [0, 1e+06]
time_per_cycle: 0.04  # wall-clock seconds per step, growth included (budget=time) [0, 60]
batch_size: 16  # growth iterations whose root-tree Extends are vectorised together (1 = sequential) [1, 4096]
initial_iterations: 600  # extra growth iterations at the first step after reset [0, 1e+07]
goal_bias: 0.05  # probability of sampling the goal itself [0, 1]
goal_tolerance: 0.25  # REACHED when the robot is this close to the goal, m [0.001, 100]
w_dist: 1.0  # eq. 5 distance weight w1, 1/m [0, 1e+06]
w_angle: 0.3  # eq. 5 angle weight w2, 1/rad [0, 1e+06]
risk_threshold: 0.3  # a node with P_static above this (and above its parent's) is rejected / pruned [1e-06, 1]
people_risk_threshold: 0.6  # ... and one with P_collision above this (>= risk_threshold; and above its parent's P_static); also the passive-safety limit [1e-06, 1]
clearance_margin: 0.02  # extra clearance beyond the robot radius, m [0, 10]
braking_check: true  # a node also needs clearance for a full-deceleration stop
arc_samples: 4  # poses checked along each motion of dt [1, 100]
selection: geodesic  # goal distance used to rank branch ends {geodesic, euclidean}
w_risk: 0.5  # selection: metres of goal distance per unit of (1 - survival) [0, 1e+06]
w_time: 0.05  # selection: metres per second of branch duration [0, 1e+06]
min_branch_steps: 10  # selection: only branch ends this deep (or in the goal region) qualify while the tree has any [1, 1000]
w_risk_near: 10.0  # selection: metres of goal distance per unit of (1 - survival of the first risk_near_steps levels) [0, 1e+06]
risk_near_steps: 8  # levels (from the root) whose survival w_risk_near weighs [1, 1000]
pose_tolerance: 0.1  # re-root on the child within this distance of the measured pose, m [0, 100]
angle_tolerance: 0.2  # ... and within this heading difference, rad [0, 3.14159]
fallback: evade  # no safe branch: evade (control of widest predicted gap) or brake {evade, brake}
evade_steps: 10  # evade: look-ahead of the roll-outs (first control, then held or braked), in steps of dt [1, 1000]
rest_check: hard  # passive safety: hard (nodes need a stop at a_max clear of predicted people) or off {hard, off}
rest_hold: 0.0  # ... and the robot at rest there stays clear this long after stopping, s (0: passive safety, at rest when touched) [0, 60]
rest_steps: 3  # ... checked for nodes up to this depth: the branch the robot commits to before it replans [1, 1000]
rest_unavoidable: 2.0  # ... leaving out the people who would reach the robot at rest within this many s even if it braked now (0: nobody) [0, 60]
turn_in_place: true  # a branch leaving more than turn_angle off the heading: turn toward it at the lowest reachable speed first
turn_angle: 1.5707963267948966  # ... the angle, rad [0, 3.14159]
dodge_steps: 10  # the chosen branch, then rest at its end, meets a predicted person within this many steps of dt: take the root child whose evasive roll-out meets them later (0: off) [0, 1000]
slow_gap: 1.0  # near people the speed limit falls linearly below this predicted surface gap, m (0: off) [0, 100]
slow_speed: 0.3  # ... to this speed at zero gap, m/s (faster nodes must brake at a_max) [0, 100]
