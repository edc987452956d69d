# python -m model.evaluate checkpoint=<.pt|.onnx> [dataset=...]   (model.evaluate.evaluate(cfg); docs/model.md)
checkpoint: ???               # a .pt from model.train (PyTorch) or a .onnx from model.export (the plugin's onnxruntime model)
dataset: null                 # null = the dataset recorded in the .pt; required for a .onnx (the export records none)
out_dir: null                 # metrics.json, report.md, regions.png; null = reports/<YYYY-MM-DD_HH-MM-SS> under the current directory
splits: [val, test]           # splits the dataset lacks (0 samples) are skipped with a note; all of them empty = an error
max_samples: null             # per split (its first rows); null = all
batch_size: 64
threshold: null               # null = the file's (checkpoint threshold / ONNX metadata)
coverage_radius_px: 10.0      # A* path cell counts as covered within this distance of a region point
connectivity_samples: 200     # per map family per split: its first samples run through plugin.guidance.region.net_infer (null = all, 0 = none)
max_iter: 5                   # inferences with iterative re-inference (plugin default)
relaxed_threshold: 0.3        # netInfer retries a pass that does not connect with this lower threshold (plugin default; null = no retry)
link_radius_px: 20.0          # BFS link radius (plugin default, px of the training map)
seed: 0                       # clouds drawn by net_infer: default_rng([seed, row])
grid_split: test              # split drawn in regions.png (the first evaluated one when it is skipped or not in splits)
grid_samples: 6               # maps in regions.png
device: auto                  # PyTorch only (auto = cuda if present); ONNX runs on the CPU
threads: 1                    # CPU threads of the network (torch / onnxruntime intra-op; 1 = the plugin's default, fastest for netInfer's one-cloud runs); null = torch's default, every core for onnxruntime
workers: 0                    # processes for the feature + index pre-pass (0 = this process)
progress: true

hydra:                        # no outputs/ clutter: run in the current directory, log to stdout only
  run:
    dir: .
  output_subdir: null
  job:
    chdir: false

defaults:
  - _self_
  - override hydra/job_logging: stdout
