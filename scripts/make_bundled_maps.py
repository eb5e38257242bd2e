#!/usr/bin/env python3
"""Regenerate the bundled maps models/{scn,scn_loss,scl,ae,ae_loss}.pt and models/MANIFEST.json.

    python scripts/make_bundled_maps.py [--epochs 200] [--jobs 2]
    python scripts/make_bundled_maps.py --robot ur5      # models/ur5/{scn,ae}.pt

The Panda's five maps sit in models/; another arm's (`--robot`, a bundled profile) in
models/<robot>/, only the two kinds its study table and `teleop --robot R` use (SCN and AE;
`train --robot R --all-kinds` makes the rest in minutes). One manifest lists them all, an
arm's files by their path under models/ ("ur5/scn.pt").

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
ARM_MAPS = ("scn.pt", "ae.pt")  # bundled for each other arm
PANDA = "panda"
METRICS = ("val_loss", "test_mse", "log10_test_mse", "test_relative_error", "oddness_residual",
           "lipschitz_target", "lipschitz_bound", "max_jacobian_norm", "parameter_count", "action_scale")


def train_args(name: str, epochs: int, seed: int, out_dir: str, robot: str = PANDA) -> list[str]:
    kind, odd = MAPS[name]
    arm = [] if robot == PANDA else ["--robot", robot]
    return [*arm, "--data", DATA, "--map", kind, *(["--odd-loss"] if odd else []), "--epochs", str(epochs),
            "--seed", str(seed), "--threads", "1", "--no-progress", "--out", f"{out_dir}/{name}"]


def manifest_entry(name: str, path: Path, argv: list[str]) -> dict:
    """The manifest's record of one trained file: digest, kind, command, metrics."""
    report = json.loads(report_paths(path)[0].read_text())
    assert report["sha256"] == file_sha256(path), f"{path} changed after its report was written"
    kind, odd = MAPS[name]
    return {
        "sha256": file_sha256(path),
        "kind": kind,
        "odd_loss": odd,
        "lipschitz": report["request"]["lipschitz"],
        "command": shlex.join(["train", *argv]),
        "metrics": {k: report["metrics"][k] for k in METRICS}
        | {"best_epoch": report["training"]["best_epoch"], "epochs": report["training"]["epochs_run"],
           "train_seconds": report["training"]["seconds"]},
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--epochs", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--jobs", type=int, default=2, help="train runs at once (one thread each)")
    parser.add_argument("--out", default="models", help="folder, relative to the repository root")
    parser.add_argument("--only", nargs="+", choices=sorted(MAPS), help="retrain these; keep the others")
    parser.add_argument("--robot", default=PANDA, help=f"a bundled profile; not {PANDA}: models/<robot>/")
    args = parser.parse_args()
    exe = Path(sys.executable).with_name("train")
    bundled = list(MAPS) if args.robot == PANDA else list(ARM_MAPS)
    names = args.only or bundled
    out_dir = args.out if args.robot == PANDA else f"{args.out}/{args.robot}"
    prefix = "" if args.robot == PANDA else f"{args.robot}/"
    start = time.monotonic()

    def run(name: str) -> tuple[str, int, float]:
        t0 = time.monotonic()
        argv = train_args(name, args.epochs, args.seed, out_dir, args.robot)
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
    files = dict(old.get("files", {}))
    for name in names:
        argv = train_args(name, args.epochs, args.seed, out_dir, args.robot)
        files[prefix + name] = manifest_entry(name, ROOT / out_dir / name, argv)
    manifest = {"format": 1, "data": DATA, "regenerate": "python scripts/make_bundled_maps.py",
                "files": files}
    manifest_path.write_text(json.dumps(manifest, indent=1) + "\n")
    print(f"wrote {manifest_path.relative_to(ROOT)}; total {time.monotonic() - start:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
