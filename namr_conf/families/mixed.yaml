# The shipped network's training mix (docs/datagen.md, checkpoints/README.md): the paper's random
# maps plus five procedural families with the structure of real maps. `offices` is held out of
# training on purpose: it is the out-of-distribution test family (conf/families/offices.yaml).
random: 0.4
rooms: 0.12
thin_walls: 0.12
aisles: 0.12
maze: 0.12
clutter: 0.12
