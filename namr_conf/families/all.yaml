# Every family in equal parts (a per-family test set: model.evaluate reports each family).
random: 1.0
rooms: 1.0
offices: 1.0
thin_walls: 1.0
aisles: 1.0
maze: 1.0
clutter: 1.0
