# The paper's dataset: NIRRT*-style random rectangles and discs only (the `maps:` group).
random: 1.0
