"""`evaluate`: the paper's experiments, writing Markdown + CSV tables and PNG figures.

    evaluate {regression,linearization,teleop-sim,reversibility,lipschitz,all}
             [--out DIR] [--data DIR|none] [--quick] [--tasks T ...] [--maps M ...]
             [--seeds S ...] [--epochs N] [--lipschitz λ ...] [--spaces pose joint] [--threads N] [--jobs N]

Trained maps are cached in DIR/runs and reused (by every sub-command, and by a later
call: a run is resumable, and can be split by --tasks / --maps / --seeds / --spaces). Not a ROS
node: it needs no ROS graph. See actionmap_teleop/eval/experiments.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

SUBCOMMANDS = ("regression", "linearization", "teleop-sim", "reversibility", "lipschitz", "all")


def parse_args(argv: list[str]) -> argparse.Namespace:
    from actionmap_teleop.data.robotasks9 import REGRESSION_TASKS
    from actionmap_teleop.eval.experiments.runs import VARIANTS
    from actionmap_teleop.eval.experiments.suite import SPACES

    p = argparse.ArgumentParser(prog="evaluate", description=__doc__.split("\n\n")[0])
    p.add_argument("experiment", choices=SUBCOMMANDS)
    p.add_argument("--out", type=Path, default=Path("out/evaluate"),
                   help="output directory (default out/evaluate)")
    p.add_argument("--data", help="RoboTasks9 folder, or 'none' for generated data only "
                                  "(default: ../shared/datasets/robotasks9 when it exists)")
    p.add_argument("--quick", action="store_true", help="few epochs, one seed, two tasks, few trajectories")
    p.add_argument("--tasks", nargs="+", help=f"RoboTasks9 tasks (default: {' '.join(REGRESSION_TASKS)})")
    p.add_argument("--maps", nargs="+", choices=list(VARIANTS), help="map variants (default: all five)")
    p.add_argument("--seeds", nargs="+", type=int, help="training seeds (default 0 1 2)")
    p.add_argument("--epochs", type=int, help="training epochs (default 1000; --quick: 2)")
    p.add_argument("--lipschitz", nargs="+", type=float,
                   help="λ targets of the reversibility maps (default 1 2)")
    p.add_argument("--generated", nargs="*", choices=["planar", "cup"],
                   help="generated data sets (default both)")
    p.add_argument("--spaces", nargs="+", choices=list(SPACES),
                   help="RoboTasks9 spaces of the regression table and linearisation (default: pose joint)")
    p.add_argument("--threads", type=int, default=2, help="torch threads (default 2)")
    p.add_argument("--jobs", type=int, default=1,
                   help="train maps in this many processes, each with --threads threads (default 1: "
                        "in this process); e.g. --jobs 2 --threads 1 on two cores")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    return p.parse_args(argv)


def settings_from(args: argparse.Namespace):
    from actionmap_teleop.eval.experiments.datasets import robotasks_dir
    from actionmap_teleop.eval.experiments.suite import Settings

    over = {}
    if args.tasks:
        over["tasks"] = tuple(args.tasks)
    if args.maps:
        over["maps"] = tuple(args.maps)
    if args.seeds:
        over["seeds"] = tuple(args.seeds)
    if args.epochs:
        over["epochs"] = args.epochs
    if args.lipschitz:
        over["lipschitz_targets"] = tuple(args.lipschitz)
    if args.generated is not None:
        over["generated"] = tuple(args.generated)
    if args.spaces:
        over["spaces"] = tuple(dict.fromkeys(args.spaces))
    over["progress"] = not args.no_progress
    over["jobs"] = max(1, args.jobs)
    over["torch_threads"] = max(1, args.threads)
    data = robotasks_dir(args.data)
    if data is not None and not data.is_dir():
        raise SystemExit(f"evaluate: RoboTasks9 folder {str(data)!r} does not exist")
    make = Settings.quick if args.quick else Settings
    return make(out=args.out, robotasks=data, **over)


def main(args=None) -> int:
    argv = sys.argv[1:] if args is None else list(args)
    ns = parse_args(argv)
    import torch

    from actionmap_teleop.eval.experiments.suite import EXPERIMENTS, run_experiments

    torch.set_num_threads(max(1, ns.threads))
    settings = settings_from(ns)
    if settings.robotasks is None:
        print("evaluate: no RoboTasks9 folder (--data); using the generated data sets only", file=sys.stderr)
    names = EXPERIMENTS if ns.experiment == "all" else (ns.experiment,)
    start = time.monotonic()
    files = run_experiments(settings, names)
    for name, written in files.items():
        print(f"{name}: " + ", ".join(str(p) for p in written.values()))
    print(f"evaluate {ns.experiment}{' --quick' if ns.quick else ''}: {time.monotonic() - start:.1f} s, "
          f"results in {settings.out}")
    return 0
