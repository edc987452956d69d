# Map-2 of the paper: scattered circular obstacles (mall); bench.scenarios.make_scenario("map2", size).
# Start near the lower-left corner facing the goal, goal near the upper-right corner.
scenario: map2      # built-in scenario map (bench.scenarios.SCENARIO_MAPS)
resolution: 0.054    # m/px: a 300 px map is 16.2 m wide
