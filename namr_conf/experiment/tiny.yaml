# @package _global_
# Tiny model and schedule for tests and smoke runs (seconds on a CPU).
model:
  levels:
    - {npoint: 32, radius: 0.3, nsample: 8, mlp: [8, 16]}
    - {npoint: 8, radius: 0.6, nsample: 8, mlp: [16, 16]}
  fp_mlps:
    - [16]
    - [8]
  head_width: 8
name: tiny
epochs: 2
batch_size: 4
optimizer:
  lr: 0.05
  momentum: 0.9
threads: 1
progress: false
