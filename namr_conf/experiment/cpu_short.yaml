# @package _global_
# Short CPU recipe for the shipped checkpoint (NOT the paper recipe): about 60-80 min on 2 cores
# for the 10000-map dataset. SGD with momentum 0.9 and a higher learning rate under a cosine
# schedule with one warm-up epoch, mild weight decay, dihedral augmentation and a 2x weight on the
# (rarer) region class so that the thresholded region keeps its recall.
name: cpu_short
epochs: 20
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
loss:
  class_weights: [1.0, 2.0]
augment: true
threads: 2
workers: 2
