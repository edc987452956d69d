# python -m model.train [key=value ...]   (model.train.train(cfg))
# Defaults are the paper's recipe: SGD, lr 0.001, batch 64, 150 epochs (a GPU job).
# Named recipes: experiment=cpu_short (the shipped CPU checkpoint), experiment=tiny (tests).
defaults:
  - model: pointnet2
  - _self_
  - experiment: null     # e.g. experiment=cpu_short (overrides the values above)

dataset: ???              # datagen output: directory, dataset.h5 or a shard file
name: default
out_dir: runs/${name}     # last.pt, best.pt, metrics.jsonl, config.yaml
seed: 0
epochs: 150
batch_size: 64            # clouds per optimizer step per process
optimizer:
  name: sgd               # sgd | adamw
  lr: 0.001
  momentum: 0.0           # the paper names SGD only
  weight_decay: 0.0
  nesterov: false
scheduler:
  name: constant          # constant | cosine | step (per optimizer step)
  warmup_epochs: 0
  min_lr_ratio: 0.0       # cosine floor, fraction of lr
  step_size: 1000         # step: steps between decays
  gamma: 0.5              # step: decay factor
loss:
  class_weights: null     # null | balanced | [w_background, w_region]
augment: false            # random mirror/transpose of each cloud (indices stay valid)
threshold: 0.5            # region probability threshold for validation metrics (stored in checkpoints)
max_train_samples: null   # use only the first n clouds of a split (quick runs)
max_val_samples: null
device: auto              # auto (CUDA if present) | cpu | cuda
amp: true                 # mixed precision on CUDA (bf16 where supported, else fp16 + GradScaler)
threads: null             # torch.set_num_threads; null = torch default
workers: 0                # processes for the feature/index pre-pass (0 = in process)
cache_dir: ${out_dir}/prepared   # features+indices of each split, computed once (null = no cache); resume reuses them; an unreadable file is rebuilt
progress: true            # tqdm bars
init: null                # a checkpoint whose weights start this run (fine-tuning; same model config); optimizer and schedule start anew
patience: null            # stop when val IoU has not risen for this many epochs (null = run all epochs)
resume: false             # true = <out_dir>/last.pt, or a checkpoint path
overwrite: false          # true = replace an earlier run in out_dir (refused otherwise, unless resume)

hydra:
  run:
    dir: outputs/train/${now:%Y-%m-%d_%H-%M-%S}
  job:
    chdir: false
