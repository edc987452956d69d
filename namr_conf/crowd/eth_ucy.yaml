# A recorded crowd in the ETH/UCY processed format (tab-separated `frame id x y`, metres, frame ids
# step 10 per 0.4 s), replayed with linear interpolation (bench.recorded.recorded_crowd; docs/crowds.md).
# Not in the default sweep (the data sets cannot be redistributed); add it with
#   python -m bench +crowd@crowd_configs.eth=eth_ucy crowd_configs.eth.path=/data/eth.txt crowds=[eth]
# Placement: xy_map = offset + R(rotation_deg) @ (scale * A(axes) @ xy_file).
kind: file
path: ???                 # the trajectory file
axes: [x, y]              # file coordinate (and sign) that becomes the map's x and y: [y, x] swaps, [-x, y] flips x
scale: 1.0                # factor on the file's metres
rotation_deg: 0.0         # counter-clockwise rotation about the file's origin, degrees
offset: [0.0, 0.0]        # metres added last: place the scene on the map
time_window: null         # [t0, t1] seconds of the file to replay (t0 becomes t = 0)
seconds_per_frame: 0.04   # frame ids step 10 per 0.4 s
run_offset_s: 60.0        # run i starts (i * run_offset_s) mod period seconds into the recording (0: every run the same)
loop: true                # repeat the recording (period = its span + one frame); nobody crosses the seam
duration: 730.0           # seconds replayed when looping
