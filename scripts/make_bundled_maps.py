#!/usr/bin/env python3
"""Regenerate the bundled maps models/{scn,scn_loss,scl,ae,ae_loss}.pt and models/MANIFEST.json.

    python scripts/make_bundled_maps.py [--epochs 200] [--jobs 2]

Each map is one `train` run on the scripted cup-task demos (scripted-cup:20:0), in a fresh
process with one torch thread (so a file is reproducible: TorchScript's class-name counters
are per process, and results repeat for a fixed thread count); `--jobs` runs run side by
side. The manifest records every file's SHA-256, its exact `train` command and metrics
from its report; the mapper trusts exactly these digests. See models/README.md.
"""

from __future__ import annotations

import argparse
import json
import shlex
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from actionmap_teleop.data.demos import file_sha256
from actionmap_teleop.train.pipeline import report_paths

ROOT = Path(__file__).resolve().parents[1]
DATA = "scripted-cup:20:0"
MAPS = {  # file -> (kind, odd regulariser)
    "scn.pt": ("scn", False),
    "scn_loss.pt": ("scn", True),
    "scl.pt": ("scl", False),
    "ae.pt": ("ae", False),
    "ae_loss.pt": ("ae", True),
}
METRICS = ("val_loss", "test_mse", "log10_test_mse", "test_relative_error", "oddness_residual",
           "lipschitz_target", "lipschitz_bound", "max_jacobian_norm", "parameter_count", "action_scale")


def train_args(name: str, epochs: int, seed: int, out_dir: str) -> list[str]:
    kind, odd = MAPS[name]
    return ["--data", DATA, "--map", kind, *(["--odd-loss"] if odd else []), "--epochs", str(epochs),
            "--seed", str(seed), "--threads", "1", "--no-progress", "--out", f"{out_dir}/{name}"]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--epochs", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--jobs", type=int, default=2, help="train runs at once (one thread each)")
    parser.add_argument("--out", default="models", help="folder, relative to the repository root")
    parser.add_argument("--only", nargs="+", choices=sorted(MAPS), help="retrain these; keep the others")
    args = parser.parse_args()
    exe = Path(sys.executable).with_name("train")
    names = args.only or list(MAPS)
    start = time.monotonic()

    def run(name: str) -> tuple[str, int, float]:
        t0 = time.monotonic()
        argv = train_args(name, args.epochs, args.seed, args.out)
        proc = subprocess.run([str(exe), *argv], cwd=ROOT, capture_output=True, text=True)
        sys.stdout.write(proc.stdout)
        if proc.returncode != 0:
            sys.stdout.write(proc.stderr)
        return name, proc.returncode, time.monotonic() - t0

    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        results = list(pool.map(run, names))
    for name, rc, seconds in results:
        print(f"{name}: exit {rc}, {seconds:.0f} s")
    if any(rc != 0 for _, rc, _ in results):
        return 1

    manifest_path = ROOT / args.out / "MANIFEST.json"
    old = json.loads(manifest_path.read_text()) if manifest_path.is_file() else {"files": {}}
    files = {}
    for name in MAPS:
        path = ROOT / args.out / name
        if name not in names and name in old.get("files", {}):
            files[name] = old["files"][name]
            continue
        report = json.loads(report_paths(path)[0].read_text())
        assert report["sha256"] == file_sha256(path), f"{name} changed after its report was written"
        kind, odd = MAPS[name]
        files[name] = {
            "sha256": file_sha256(path),
            "kind": kind,
            "odd_loss": odd,
            "lipschitz": report["request"]["lipschitz"],
            "command": shlex.join(["train", *train_args(name, args.epochs, args.seed, args.out)]),
            "metrics": {k: report["metrics"][k] for k in METRICS}
            | {"best_epoch": report["training"]["best_epoch"], "epochs": report["training"]["epochs_run"],
               "train_seconds": report["training"]["seconds"]},
        }
    manifest = {"format": 1, "data": DATA, "regenerate": "python scripts/make_bundled_maps.py",
                "files": files}
    manifest_path.write_text(json.dumps(manifest, indent=1) + "\n")
    print(f"wrote {manifest_path.relative_to(ROOT)}; total {time.monotonic() - start:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
