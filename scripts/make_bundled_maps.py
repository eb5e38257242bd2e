#!/usr/bin/env python3
"""Make the bundled maps models/{scn,scl,ae}.pt from synthetic planar-hand demonstrations.

    python scripts/make_bundled_maps.py [--out models] [--epochs 100] [--seed 0] [--threads 2]

See models/README.md for what the data are and how the maps were made.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch

from actionmap_teleop.data.preprocess import split_tuples
from actionmap_teleop.maps.demos import synthetic_demonstrations
from actionmap_teleop.maps.model_file import export_map, load_map
from actionmap_teleop.maps.training import TrainConfig, train_map

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "models")
    parser.add_argument("--epochs", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--kinds", nargs="+", default=["scn", "scl", "ae"])
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    start = time.monotonic()
    demos = synthetic_demonstrations()
    split = split_tuples(demos, seed=args.seed)  # EMA γ=0.2, stride 3, 90/5/5 tuples
    tr, va, te = split.train, split.val, split.test
    print(
        f"{len(demos)} demonstrations, {demos.num_samples} samples -> {len(tr)}/{len(va)}/{len(te)} tuples, "
        f"{time.monotonic() - start:.1f} s; data {split.fingerprint[:19]}"
    )

    for kind in args.kinds:
        t0 = time.monotonic()
        result = train_map(
            kind, tr.x, tr.xdot, va.x, va.xdot, TrainConfig(epochs=args.epochs, seed=args.seed)
        )
        meta = result.metadata(split.sample_period, split.stride, split.fingerprint)
        path = export_map(result.decoder, meta, args.out / f"{kind}.pt")
        amap = load_map(path)
        # Deployed reconstruction of the test tuples (SCL: after Gram–Schmidt), relative to Σ‖ẋ‖².
        pred = amap.batch(te.x, result.joystick_actions(te.x, te.xdot))
        rel = float(np.sum((pred - te.xdot) ** 2) / np.sum(te.xdot**2))
        print(
            f"{kind}: {amap.parameter_count} parameters, val loss {result.history[0].val_loss:.4f} -> "
            f"{result.best_val_loss:.4f} (best epoch {result.best_epoch}), action scale "
            f"{result.action_scale:.3f}, L {result.lipschitz_bound:.3g}, deployed test error {rel:.4f}, "
            f"{path.stat().st_size / 1e6:.2f} MB, {time.monotonic() - t0:.0f} s"
        )
    print(f"total {time.monotonic() - start:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
