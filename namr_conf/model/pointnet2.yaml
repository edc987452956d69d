# PointNet++ segmentation (model.pointnet2.PointNet2Config; fields one to one).
# Radii are in normalised coordinates (the map spans [-1, 1]); npoint/nsample are counts.
levels:
  - {npoint: 256, radius: 0.1, nsample: 16, mlp: [32, 64]}
  - {npoint: 64, radius: 0.25, nsample: 16, mlp: [64, 128]}
  - {npoint: 16, radius: 0.5, nsample: 16, mlp: [128, 256]}
fp_mlps:            # feature propagation, coarsest level first, last one onto the N input points
  - [128]
  - [64]
  - [32]
head_width: 32
dropout: 0.0
features: paper     # paper (9 columns) | geodesic (12: + shortest-path distances and detour; plugin.guidance.features)
in_features: null   # null = the feature set's column count
point_dim: 2
num_classes: 2
