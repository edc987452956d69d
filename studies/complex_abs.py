"""Which float32 formula reproduces numpy's complex ``abs`` (the distances of farthest point sampling)?

    .venv/bin/python -m studies.complex_abs [--samples 5000000] [--seed 0]

``plugin.world.kernels.farthest_points`` must give the very distances numpy's float32 complex
``abs`` gives, since they define the training indices. This counts, over random coordinate
differences in [-2, 2], how often each candidate formula differs from ``np.abs`` of the complex64
difference (vectorised numpy here, the same operations as the kernel's scalar loop):

* ``hypot``: correctly rounded, ``float32(sqrt(x^2 + y^2))`` in float64;
* ``scaled``: ``larger * sqrt(1 + ratio^2)``, ``ratio = smaller / larger``, all in float32;
* ``scaled, fma``: the same with ``ratio * ratio + 1`` fused (exact in float64, rounded once):
  the kernel's formula.
"""

from __future__ import annotations

import argparse

import numpy as np


def mismatches(samples: int, seed: int) -> dict[str, int]:
    """Differences from ``np.abs`` (complex64) of each formula over ``samples`` random points."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(-2.0, 2.0, samples).astype(np.float32)
    y = rng.uniform(-2.0, 2.0, samples).astype(np.float32)
    z = np.empty(samples, np.complex64)
    z.real, z.imag = x, y
    want = np.abs(z)
    ax, ay = np.abs(x), np.abs(y)
    larger, smaller = np.maximum(ax, ay), np.minimum(ax, ay)
    ratio = smaller / np.maximum(larger, np.float32(1e-30))
    exact = np.sqrt(x.astype(np.float64) ** 2 + y.astype(np.float64) ** 2).astype(np.float32)
    scaled = larger * np.sqrt(np.float32(1.0) + ratio * ratio)
    fused = (ratio.astype(np.float64) * ratio.astype(np.float64) + 1.0).astype(np.float32)
    scaled_fma = larger * np.sqrt(fused)
    return {
        name: int(np.count_nonzero(got != want))
        for name, got in (("hypot", exact), ("scaled", scaled), ("scaled, fma", scaled_fma))
    }


def main(argv: list[str] | None = None) -> dict[str, int]:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--samples", type=int, default=5_000_000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    counts = mismatches(args.samples, args.seed)
    print(f"numpy {np.__version__}, {args.samples} random differences: distances unlike np.abs (complex64)")
    print("| formula | mismatches | share |\n|---|---|---|")
    for name, count in counts.items():
        print(f"| {name} | {count} | {count / args.samples:.2%} |")
    return counts


if __name__ == "__main__":
    main()
