"""`train`: fit an action map on demonstrations and export it as a model file.

    ros2 run actionmap_teleop train --data <source> --map scn|scl|ae [--odd-loss]
        [--lipschitz λ] [--epochs N] [--seed S] [--threads T | --processes P] [--precision fp32|bf16]
        [--native] --out <file.pt>

Not a ROS node: it reads data, trains (train.pipeline.train_to_file, the fast loop of
train.loop, with the arguments as one train.settings.TrainSettings, checked there) and
writes <file.pt>, <stem>.report.json and <stem>.loss.png (each atomically). Bad data are
refused before training (exit 2), as is a run whose loss turns NaN/Inf (exit 2, nothing
written). Ctrl-C finishes the current epoch and exports the best model so far (exit 130,
the only way to get 130); a second Ctrl-C stops at once, still exporting the best finished
epoch.
"""

from __future__ import annotations

import argparse
import shlex
import signal
import sys
import threading
from pathlib import Path

EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130


def build_parser() -> argparse.ArgumentParser:
    from ..maps.models import KINDS
    from ..train.settings import PRECISIONS
    from ..train.sources import SYNTAX

    parser = argparse.ArgumentParser(
        prog="train",
        description="Train an action map (METHOD.md §3) on demonstrations and export it for the mapper.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=SYNTAX
        + "\n\nwrites <out>, <out stem>.report.json (metrics, history) and <out stem>.loss.png.\n"
        "Ctrl-C exports the best model so far. The mapper loads only maps whose SHA-256 is in\n"
        "models/MANIFEST.json or an allow list: `sha256sum <out> >> my_maps.txt`, then\n"
        "mapper model_allow_list:=my_maps.txt (teleop --allow-list my_maps.txt).",
    )
    parser.add_argument("--data", required=True, help="where the demonstrations come from (see below)")
    parser.add_argument("--map", required=True, choices=KINDS, help="map kind")
    parser.add_argument("--odd-loss", action="store_true",
                        help='add the odd regulariser (the "(Loss)" variants)')
    parser.add_argument("--lipschitz", type=float, default=None, metavar="λ",
                        help="project the decoder to this per-layer Lipschitz target after every step")
    parser.add_argument("--epochs", type=int, default=1000, help="epochs (default 1000)")
    parser.add_argument("--seed", type=int, default=0,
                        help="initialisation, batch order and split (default 0)")
    parser.add_argument("--batch-size", type=int, default=256, help="mini-batch size (default 256)")
    parser.add_argument("--lr", type=float, default=1e-3, help="Adam learning rate (default 1e-3)")
    parser.add_argument("--threads", type=int, default=None,
                        help="torch CPU threads (default: torch's); results repeat for a fixed count")
    parser.add_argument("--processes", type=int, default=1,
                        help="split every mini-batch over this many processes, one thread each "
                        "(e.g. 2 on a 2-core machine, usually faster than --threads 2: see "
                        "bench/bench_training.py); results repeat for a fixed count (default 1)")
    parser.add_argument("--native", action="store_true",
                        help="SCN, fp32: run the training step and Adam in C++ (the same maths, "
                        "faster; built on first use with g++ and ninja, about 30 s)")
    parser.add_argument("--precision", choices=PRECISIONS, default="fp32",
                        help="GEMM operand precision of the fast loop: bf16 is faster on CPUs with bf16 "
                        "matrix units; weights, gradients and Adam stay fp32 (default fp32)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--out", required=True, type=Path, help="model file to write (e.g. my_scn.pt)")
    return parser


def main(args: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if args is None else args)
    ns = build_parser().parse_args(argv)
    import torch

    from ..train.native import NativeUnavailableError
    from ..train.pipeline import TrainingError, prepare_data, train_to_file
    from ..train.settings import TrainSettings
    from ..train.sources import DataError

    if ns.threads is not None:
        if ns.threads < 1:
            print("train: error: --threads must be at least 1", file=sys.stderr)
            return EXIT_BAD_INPUT
        if ns.processes > 1 and ns.threads != 1:
            print("train: error: --processes runs one thread per process; leave out --threads",
                  file=sys.stderr)
            return EXIT_BAD_INPUT
        torch.set_num_threads(ns.threads)
    try:
        settings = TrainSettings(
            data=ns.data, kind=ns.map, out=ns.out, odd_loss=ns.odd_loss, lipschitz=ns.lipschitz,
            epochs=ns.epochs, seed=ns.seed, batch_size=ns.batch_size, lr=ns.lr, precision=ns.precision,
            processes=ns.processes, native=ns.native,
            command=shlex.join(["train", *argv]),
        )
    except ValueError as err:
        print(f"train: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT

    stop = threading.Event()

    def on_sigint(signum, frame) -> None:
        if stop.is_set():
            raise KeyboardInterrupt
        stop.set()
        print("\ntrain: Ctrl-C: finishing this epoch, then exporting the best model so far "
              "(Ctrl-C again to stop now)", file=sys.stderr, flush=True)

    previous = signal.signal(signal.SIGINT, on_sigint)
    try:
        split = prepare_data(settings.data, seed=settings.seed, batch_size=settings.batch_size)
        if stop.is_set():
            print("train: interrupted before training; nothing written", file=sys.stderr)
            return EXIT_INTERRUPTED
        parallel = _parallelism(ns.processes, torch.get_num_threads())
        print(f"train: {split.source}: {len(split.train)}/{len(split.val)}/{len(split.test)} tuples "
              f"(train/val/test), {parallel}", file=sys.stderr, flush=True)
        report = train_to_file(settings, split=split, progress=not ns.no_progress, stop=stop.is_set,
                               log=lambda text: print(f"train: {text}", file=sys.stderr, flush=True))
    except (DataError, TrainingError, NativeUnavailableError) as err:
        print(f"train: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        if not stop.is_set():  # not a Ctrl-C of ours: a failure, not an interruption
            print("train: error: training stopped before the first epoch finished; nothing written",
                  file=sys.stderr)
            return EXIT_BAD_INPUT
        print("train: interrupted before the first epoch finished; nothing written", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        signal.signal(signal.SIGINT, previous)

    t, m = report["training"], report["metrics"]
    print(
        f"train: wrote {report['files']['model']} (best epoch {t['best_epoch']} of {t['epochs_run']}, "
        f"val loss {m['val_loss']:.4g}, test MSE {m['test_mse']:.3g}, relative error "
        f"{m['test_relative_error']:.3g}, L {m['lipschitz_bound']:.3g}, {t['seconds']:.0f} s)\n"
        f"train: report {report['files']['report']}, plot {report['files']['plot']}\n"
        f"train: sha256 {report['sha256']}"
    )
    if t["interrupted"]:
        print(f"train: interrupted after {t['epochs_run']} epochs: exported the best model so far",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    return 0


def _parallelism(processes: int, threads: int) -> str:
    return f"{processes} processes of 1 thread" if processes > 1 else f"{threads} threads"
