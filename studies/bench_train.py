"""Training-speed benchmark of the default PointNet++ config on this CPU.

``python -m studies.bench_train [--dataset data/dataset] [--batch 64] [--threads 2] [--steps 5]``

Reports (JSON on stdout): parameters, seconds per optimizer step, training clouds/s, the implied
time per epoch for a 10000-map dataset (8000 training clouds + 1000 validation clouds), the
feature+index pre-pass cost per cloud, the PyTorch forward latency of one cloud and the process's
peak RSS. Clouds come from ``--dataset`` (its train split) or, without one, are uniform random
points with random features (same shapes, indices from the same plugin function).
"""

from __future__ import annotations

import argparse
import json
import resource
import time

import numpy as np
import torch
import torch.nn.functional as F

from model.data import CloudSet, open_checked, prepare_split
from model.pointnet2 import PointNet2Config, PointNet2Seg, count_parameters
from plugin.guidance.features import NUM_FEATURES
from plugin.guidance.pointnet_indices import compute_indices


def _clouds(
    dataset: str | None, count: int, num_points: int, config: PointNet2Config, seed: int
) -> tuple[CloudSet, float]:
    t0 = time.perf_counter()
    if dataset:
        ds = open_checked(dataset)
        arrays = ds.load_split("train", in_memory=False)
        small = {k: np.asarray(arrays[k][:count]) for k in ("points", "labels", "start", "goal")}
        small["maps"] = arrays["maps"]
        data = prepare_split(small, config.index_levels(), progress=False)
        ds.close()
    else:
        rng = np.random.default_rng(seed)
        xy = rng.uniform(-1, 1, (count, num_points, 2)).astype(np.float32)
        feats = np.concatenate([xy, rng.normal(size=(count, num_points, NUM_FEATURES - 2)).astype(np.float32)], -1)
        per = [compute_indices(c, config.index_levels()) for c in xy]
        data = CloudSet(
            features=feats,
            labels=(rng.random((count, num_points)) < 0.1).astype(np.uint8),
            indices={k: np.stack([p[k] for p in per]) for k in per[0]},
            rows=np.arange(count),
        )
    return data, (time.perf_counter() - t0) / count


def main() -> None:
    """Run the benchmark and print its JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dataset", default=None)
    parser.add_argument("--batch", type=int, default=64)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--steps", type=int, default=5)
    parser.add_argument("--points", type=int, default=2048)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    config = PointNet2Config()
    model = PointNet2Seg(config)
    data, prep_s = _clouds(args.dataset, args.batch, args.points, config, args.seed)
    feats, idx, labels = data.batch(np.arange(args.batch))
    optimizer = torch.optim.SGD(model.parameters(), lr=0.01, momentum=0.9)
    times = []
    for step in range(args.steps + 2):
        t0 = time.perf_counter()
        loss = F.nll_loss(model(feats, idx).reshape(-1, 2), labels.reshape(-1))
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        if step >= 2:  # two warm-up steps
            times.append(time.perf_counter() - t0)
    model.eval()
    with torch.no_grad():
        t0 = time.perf_counter()
        for _ in range(5):
            model.region_prob(feats[:1], {k: v[:1] for k, v in idx.items()})
        infer_s = (time.perf_counter() - t0) / 5
        t0 = time.perf_counter()
        model.region_prob(feats, idx)
        eval_s = (time.perf_counter() - t0) / args.batch
    step_s = float(np.median(times))
    clouds_per_s = args.batch / step_s
    result = {
        "parameters": count_parameters(model),
        "batch": args.batch,
        "threads": args.threads,
        "points": int(feats.shape[1]),
        "data": args.dataset or "random",
        "step_s_median": step_s,
        "step_s_min": float(min(times)),
        "train_clouds_per_s": clouds_per_s,
        "epoch_s_10000_maps": 8000 / clouds_per_s + 1000 * eval_s,
        "prepass_s_per_cloud": prep_s,
        "torch_infer_1_cloud_s": infer_s,
        "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
