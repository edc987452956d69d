model:
  levels:
  - npoint: 256
    radius: 0.1
    nsample: 16
    mlp:
    - 32
    - 64
  - npoint: 64
    radius: 0.25
    nsample: 16
    mlp:
    - 64
    - 128
  - npoint: 16
    radius: 0.5
    nsample: 16
    mlp:
    - 128
    - 256
  fp_mlps:
  - - 128
  - - 64
  - - 32
  head_width: 32
  dropout: 0.0
  features: geodesic
  in_features: null
  point_dim: 2
  num_classes: 2
dataset: data/mixed
name: cpu_short
out_dir: runs/geo
seed: 0
epochs: 14
batch_size: 32
optimizer:
  name: sgd
  lr: 0.05
  momentum: 0.9
  weight_decay: 0.0001
  nesterov: true
scheduler:
  name: cosine
  warmup_epochs: 1
  min_lr_ratio: 0.01
  step_size: 1000
  gamma: 0.5
loss:
  class_weights:
  - 1.0
  - 2.0
augment: true
threshold: 0.5
max_train_samples: null
max_val_samples: null
device: auto
amp: true
threads: 2
workers: 2
cache_dir: runs/geo/prepared
progress: false
init: null
patience: 4
resume: false
overwrite: false
