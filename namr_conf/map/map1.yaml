# Map-1 of the paper: grid-arranged rectangular blocks (warehouse); bench.scenarios.make_scenario("map1", size).
# Start near the lower-left corner facing the goal, goal near the upper-right corner.
scenario: map1      # built-in scenario map (bench.scenarios.SCENARIO_MAPS)
resolution: 0.054    # m/px: a 300 px map is 16.2 m wide
