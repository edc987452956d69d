# python -m model.export checkpoint=<.pt> out=<.onnx>   (model.export.export(cfg))
checkpoint: ???
out: ???
dataset: null          # parity samples (test split); null = the dataset recorded in the checkpoint
parity_samples: 16     # clouds compared between onnxruntime and PyTorch
threshold: null        # region threshold stored in the metadata; null = the checkpoint's
opset: 18

hydra:
  run:
    dir: outputs/export/${now:%Y-%m-%d_%H-%M-%S}
  job:
    chdir: false
