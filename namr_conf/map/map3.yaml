# Map-3 of the paper: blocks and circles (urban); bench.scenarios.make_scenario("map3", size).
# Start near the lower-left corner facing the goal, goal near the upper-right corner.
scenario: map3      # built-in scenario map (bench.scenarios.SCENARIO_MAPS)
resolution: 0.054    # m/px: a 300 px map is 16.2 m wide
