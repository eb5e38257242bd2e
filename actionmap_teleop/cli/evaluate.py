"""`evaluate`: the paper's experiments, writing Markdown + CSV tables and PNG figures.

    evaluate {regression,linearization,teleop-sim,reversibility,lipschitz,all}
             [--out DIR] [--data DIR|none] [--quick] [--tasks T ...] [--maps M ...]
             [--seeds S ...] [--epochs N] [--lipschitz λ ...] [--spaces pose joint]
             [--ema auto|none|γ] [--threads N] [--jobs N] [--ray [ADDRESS]] [--robot R]

Trained maps are cached in DIR/runs and reused (by every sub-command, and by a later
call: a run is resumable, also after Ctrl-C or a kill, and can be split by --tasks / --maps /
--seeds / --spaces). Maps train in this process, in --jobs N local processes, or as Ray tasks
(--ray: a local Ray started for the run, or a cluster's address); each is cached as it
finishes. DIR/settings.json records every invocation (command, commit, CPU, wall time).
Exit status: 0, 1 when a map failed to train twice (the others are cached; the experiments
that need it are skipped), 2 for bad arguments (or --ray without Ray installed), 130 on
Ctrl-C. Not a ROS node: it needs no ROS graph. See actionmap_teleop/eval/experiments.

`--robot R` (not the Panda) evaluates the maps of RoboTasks9's joint space on that arm: each
task's demos the arm reaches, retargeted by IK (data/robotasks9_retarget.py; data sets
joint@R:<task>). Only `regression` and `linearization` (and `all`: those two) apply: the
other experiments and the pose space are of the generated Panda / planar sets.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import shlex
import signal
import sys
import threading
import time
from pathlib import Path

EXIT_FAILED = 1
EXIT_USAGE = 2  # as argparse's
EXIT_INTERRUPTED = 130

SUBCOMMANDS = ("regression", "linearization", "teleop-sim", "reversibility", "lipschitz", "all")
ANY_ARM = ("regression", "linearization")  # the experiments `--robot` (another arm) applies to


def parse_args(argv: list[str]) -> argparse.Namespace:
    from actionmap_teleop.data.robotasks9 import REGRESSION_TASKS
    from actionmap_teleop.eval.experiments.runs import VARIANTS
    from actionmap_teleop.eval.experiments.suite import SPACES

    p = argparse.ArgumentParser(prog="evaluate", description=__doc__.split("\n\n")[0])
    p.add_argument("experiment", choices=SUBCOMMANDS)
    p.add_argument("--out", type=Path, default=Path("out/evaluate"),
                   help="output directory (default out/evaluate)")
    p.add_argument("--data", help="RoboTasks9 folder, or 'none' for generated data only (default: "
                                  "$ROBOTASKS9_DIR, else ../shared/datasets/robotasks9 when it exists)")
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
    p.add_argument("--ema", default="auto", type=_ema,
                   help="EMA smoothing of every data set: auto (per source, METHOD §2: none for "
                        "RoboTasks9, 0.2 for the generated sets), none, or a γ such as 0.2 (default auto)")
    p.add_argument("--threads", type=int, default=2, help="torch threads of each training run (default 2)")
    p.add_argument("--jobs", type=int, default=None,
                   help="train this many maps at a time in local processes, each with --threads threads "
                        "(default 1: in this process); e.g. --jobs 2 --threads 1 on two cores. With --ray "
                        "and no address: the local Ray's workers (default: cores / threads)")
    p.add_argument("--ray", nargs="?", const="local", default=None, metavar="ADDRESS",
                   help="train every map as a Ray task (num_cpus = --threads): on a local Ray started for "
                        "the run, or on the cluster at ADDRESS (auto, ray://host:10001); needs "
                        "pip install .[ray]")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.add_argument("--robot", default="panda",
                   help="the arm of the joint-space RoboTasks9 sets (default panda; another arm: its "
                        f"reachable demos, retargeted by IK; experiments {', '.join(ANY_ARM)} only)")
    return p.parse_args(argv)


def robot_settings(args: argparse.Namespace) -> dict:
    """Settings overrides for --robot: another arm than the Panda gets only the joint space and no
    generated sets; ValueError naming the way out for what does not apply."""
    from actionmap_teleop.robot.profile import load_profile

    name = load_profile(args.robot).name
    if name == "panda":
        return {}
    if args.experiment not in (*ANY_ARM, "all"):
        raise ValueError(f"--robot {name}: {args.experiment} uses the generated Panda/planar data sets; "
                         f"on another arm only {', '.join(ANY_ARM)} (or all: those) apply")
    if args.spaces and args.spaces != ["joint"] or args.generated:
        raise ValueError(f"--robot {name}: only the joint space of RoboTasks9 is retargeted (no --spaces "
                         "pose, no --generated)")
    return {"robot": name, "spaces": ("joint",), "generated": ()}


def _ema(text: str) -> str:
    """--ema's value as Settings.ema spells it: "auto", "none" or a γ in (0, 1]."""
    from actionmap_teleop.data.preprocess import EMA_AUTO, ema_label, parse_ema

    if text == EMA_AUTO:
        return text
    try:
        return ema_label(parse_ema(text))
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def workers(args: argparse.Namespace) -> int:
    """Maps at a time: --jobs, or for a local Ray the cores this process may use / --threads."""
    if args.jobs is not None:
        return max(1, args.jobs)
    if args.ray == "local":
        return max(1, len(os.sched_getaffinity(0)) // max(1, args.threads))
    return 1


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
    over["jobs"] = workers(args)
    over["torch_threads"] = max(1, args.threads)
    over["ray"] = args.ray
    over["ema"] = args.ema
    over.update(robot_settings(args))
    data = robotasks_dir(args.data)
    if data is not None and not data.is_dir():
        raise SystemExit(f"evaluate: RoboTasks9 folder {str(data)!r} does not exist")
    make = Settings.quick if args.quick else Settings
    return make(out=args.out, robotasks=data, **over)


@contextlib.contextmanager
def sigterm_as_interrupt():
    """`kill PID` (SIGTERM) stops a run as Ctrl-C does: workers cancelled, the record marked
    interrupted, exit 130. A run started with `&` from a script or `nohup` ignores SIGINT (the
    shell's rule for background jobs), so SIGTERM is how such a run is stopped cleanly."""
    def interrupt(signum, frame):
        raise KeyboardInterrupt

    if threading.current_thread() is not threading.main_thread():
        yield  # only the main thread may take signals (a caller running main() in a thread)
        return
    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def main(args=None) -> int:
    argv = sys.argv[1:] if args is None else list(args)
    ns = parse_args(argv)
    import torch

    from actionmap_teleop.eval.experiments.suite import EXPERIMENTS, run_experiments
    from actionmap_teleop.jobs.scheduler import BackendError, ray_missing

    if ns.ray is not None and ray_missing():
        print(f"evaluate: --ray: {ray_missing()}", file=sys.stderr)
        return EXIT_USAGE
    torch.set_num_threads(max(1, ns.threads))
    try:
        settings = settings_from(ns)
    except ValueError as err:  # --robot: an unknown arm, or an experiment that does not apply to it
        print(f"evaluate: {err}", file=sys.stderr)
        return EXIT_USAGE
    if settings.robot != "panda" and settings.robotasks is None:
        print(f"evaluate: --robot {settings.robot} needs the RoboTasks9 folder (--data)", file=sys.stderr)
        return EXIT_USAGE
    if settings.robotasks is None:
        print("evaluate: no RoboTasks9 folder (--data); using the generated data sets only", file=sys.stderr)
    if ns.ray not in (None, "local") and ns.jobs is not None:
        print("evaluate: --jobs is ignored with a Ray address: the cluster's CPUs decide", file=sys.stderr)
    names = EXPERIMENTS if ns.experiment == "all" else (ns.experiment,)
    if settings.robot != "panda":
        names = tuple(n for n in names if n in ANY_ARM)
    start = time.monotonic()
    try:
        with sigterm_as_interrupt():
            outcome = run_experiments(settings, names, command=shlex.join(["evaluate", *argv]))
    except BackendError as err:
        print(f"evaluate: {err}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        print(f"\nevaluate: interrupted after {time.monotonic() - start:.1f} s; the maps that finished are "
              f"cached in {settings.out / 'runs'}: run the same command again to go on", file=sys.stderr)
        return EXIT_INTERRUPTED
    for name, written in outcome.files.items():
        print(f"{name}: " + ", ".join(str(p) for p in written.values()))
    print(f"evaluate {ns.experiment}{' --quick' if ns.quick else ''}: {time.monotonic() - start:.1f} s, "
          f"results in {settings.out}")
    if outcome.failed:
        print(f"evaluate: {len(outcome.failed)} map(s) failed to train (each tried twice); the others are "
              f"cached. Skipped: {', '.join(outcome.skipped) or 'nothing'}", file=sys.stderr)
        for f in outcome.failed:
            print(f"  {f.key}: {f.error}", file=sys.stderr)
        return EXIT_FAILED
    return 0
