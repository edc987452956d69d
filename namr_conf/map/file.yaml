# A map of your own (bench.filemaps.load_map_file; docs/benchmark.md, "Maps of your own").
# Not in the default sweep; copy this file to conf/map/<name>.yaml and fill it in, or add it with
#   python -m bench +map@map_configs.office=file map_configs.office.path=maps/office.yaml \
#       'map_configs.office.start=[1.0,1.0,0.0]' 'map_configs.office.goal=[8.0,6.0]' 'maps=[office]'
# Paths are relative to the working directory. A file map runs at the first of `sizes` only (its
# size is the file's); its runs carry that size in their key.
kind: file
path: ???             # a ROS map.yaml (+ its image), an image (.png, .pgm, ...) or a Moving AI .map
resolution: null      # m per pixel / cell: required for an image or a .map (a ROS map.yaml has its own)
origin: null          # [x, y] m of the lower-left corner, or center (map centre at (0, 0)); image or .map; null = [0, 0]
negate: null          # image only: true = dark pixels are free (map_server's negate)
occupied_thresh: null # image only (default 0.65); unknown and occupied both block
free_thresh: null     # image only (default 0.196): a pixel is free when (255 - v) / 255 < free_thresh
# Start and goal in world metres (theta in radians; [x, y] alone faces the goal) ...
start: null           # [x, y, theta]
goal: null            # [x, y]
# ... or a Moving AI .scen file as the source of start/goal pairs (x = column, y = row from the
# TOP; the cell centres on this map, scaled when the .scen's width/height differ):
scen: null            # path.scen
scen_index: null      # the row used (0 = the first problem; null = 0)
scen_per_run: null    # true: run r uses row scen_index + r (the file must hold enough rows)
