"""`train`: fit an action map on demonstrations and export it as a model file.

    ros2 run actionmap_teleop train --data <source> --map scn|scl|ae [--odd-loss]
        [--robot R] [--lipschitz λ] [--epochs N] [--seed S] [--threads T | --processes auto|P]
        [--native | --no-native] --out <file.pt>
    ros2 run actionmap_teleop train --data <source> --all-kinds [--robot R] ... --out <folder>

`--robot R` (a robot profile's name, config/robots/R.yaml, or a profile file; default
panda): the arm the data are of (scripted demos are made for it, bag and .npz columns are
its joints) and that the map file records, so `mapper -p robot:=R` accepts it and other
arms refuse it. `--all-kinds` trains the five bundled kinds (SCN, SCN (Loss), SCL, AE,
AE (Loss): models/'s scn.pt ... ae_loss.pt) one after another, each in a fresh process (a
file is then reproducible), into <folder>, and writes <folder>/MANIFEST.json (each file's
SHA-256, command and metrics, as models/MANIFEST.json): a mapper allow list for them.

Not a ROS node: it reads data, trains (train.pipeline.train_to_file, the fast loop of
train.loop, with the arguments as one train.settings.TrainSettings, checked there) and
writes <file.pt>, <stem>.report.json and <stem>.loss.png (each atomically). Bad data are
refused before training (exit 2), data beyond the arm's joint limits or at an implausible
period among them (data.plausibility; --allow-out-of-limits trains anyway, warning), as is
a run whose loss turns NaN/Inf (exit 2, nothing written). Processes and the native step
are chosen for this CPU unless given (train.autotune: a rule on its features and cores; one
log line says what and why). Ctrl-C finishes the current
epoch and exports the best model so far (exit 130, the only way to get 130); a second Ctrl-C
stops at once, still exporting the best finished epoch.
"""

from __future__ import annotations

import argparse
import json
import resource
import shlex
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # imported where used: --help stays light
    from ..train.settings import TrainSettings

AUTO = "auto"  # train.autotune.AUTO (not imported here: --help stays light)
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130
# --all-kinds: file -> (kind, odd regulariser), the bundled maps' names (models/MANIFEST.json).
ALL_KINDS = {"scn.pt": ("scn", False), "scn_loss.pt": ("scn", True), "scl.pt": ("scl", False),
             "ae.pt": ("ae", False), "ae_loss.pt": ("ae", True)}
MANIFEST_METRICS = ("val_loss", "test_mse", "log10_test_mse", "test_relative_error", "oddness_residual",
                    "lipschitz_target", "lipschitz_bound", "max_jacobian_norm", "parameter_count",
                    "action_scale")


def build_parser() -> argparse.ArgumentParser:
    from ..maps.models import KINDS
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
    parser.add_argument("--map", choices=KINDS, help="map kind (or --all-kinds)")
    parser.add_argument("--all-kinds", action="store_true",
                        help="train all five bundled kinds (scn, scn_loss, scl, ae, ae_loss) into the "
                        "--out folder, plus its MANIFEST.json (an allow list for them)")
    parser.add_argument("--robot", default="panda",
                        help="the arm the data are of and the map drives: a robot profile's name "
                        "(config/robots/) or file (default panda)")
    parser.add_argument("--allow-out-of-limits", action="store_true",
                        help="train on joint data beyond the robot's position or velocity limits or at an "
                        "implausible sample period (refused by default: degrees, a period in ms); "
                        "each problem is logged as a WARNING")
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
                        help="torch CPU threads (default: torch's); pins one process of T threads unless "
                        "--processes is given; results repeat for a fixed count")
    parser.add_argument("--processes", type=_processes, default=AUTO,
                        help="split every mini-batch over this many processes, one thread each; "
                        "results repeat for a fixed count (default auto: the cores on x86-64, "
                        "1 for a short run)")
    native = parser.add_mutually_exclusive_group()
    native.add_argument("--native", action="store_const", const=True, default=None,
                        help="SCN, fp32: run the training step and Adam in C++ (the same maths; built "
                        "on first use with g++ and ninja, about 30 s) (default: on CPUs with its AVX2 or "
                        "AVX-512 kernels)")
    native.add_argument("--no-native", dest="native", action="store_const", const=False,
                        help="never the C++ step")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--out", required=True, type=Path,
                        help="model file to write (e.g. my_scn.pt); with --all-kinds a folder")
    return parser


def _processes(text: str) -> str | int:
    if text == AUTO:
        return AUTO
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected 'auto' or a process count, got {text!r}") from None


def _pinned(ns: argparse.Namespace) -> dict:
    """The path fields given on the command line (train.autotune chooses the others)."""
    pinned = {}
    if ns.processes != AUTO:
        pinned["processes"] = ns.processes
    elif ns.threads is not None:
        pinned["processes"] = 1  # a thread count is a one-process path
    if ns.native is not None:
        pinned["native"] = ns.native
    if ns.threads is not None:
        pinned["threads"] = ns.threads
    return pinned


def main(args: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if args is None else args)
    ns = build_parser().parse_args(argv)
    problem = _check_map_choice(ns)
    if problem:
        print(f"train: error: {problem}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if ns.all_kinds:
        return train_all_kinds(ns, argv)
    import torch

    from ..train.native import NativeUnavailableError
    from ..train.pipeline import TrainingError
    from ..train.sources import DataError

    problem = _threads_problem(ns)
    if problem:
        print(f"train: error: {problem}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if ns.threads is not None:
        torch.set_num_threads(ns.threads)
    pinned = _pinned(ns)
    try:
        settings = _settings(ns, pinned, argv)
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
        report = _train(ns, settings, pinned, stop)
        if report is None:
            print("train: interrupted before training; nothing written", file=sys.stderr)
            return EXIT_INTERRUPTED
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
    return _summary(report)


def _settings(ns: argparse.Namespace, pinned: dict, argv: list[str]) -> TrainSettings:
    """The run's TrainSettings (ValueError if it cannot run), the auto fields at their defaults
    until train.autotune chooses them (after the data)."""
    from ..train.settings import TrainSettings

    return TrainSettings(
        data=ns.data, kind=ns.map, out=ns.out, odd_loss=ns.odd_loss, lipschitz=ns.lipschitz,
        epochs=ns.epochs, seed=ns.seed, batch_size=ns.batch_size, lr=ns.lr,
        processes=pinned.get("processes", 1), native=pinned.get("native", False),
        command=shlex.join(["train", *argv]),
    )


def _threads_problem(ns: argparse.Namespace) -> str:
    """Why --threads does not fit the other flags ("" when it does)."""
    if ns.threads is None:
        return ""
    if ns.threads < 1:
        return "--threads must be at least 1"
    if ns.processes != AUTO and ns.processes > 1 and ns.threads != 1:
        return "--processes runs one thread per process; leave out --threads"
    return ""


def _train(ns: argparse.Namespace, settings: TrainSettings, pinned: dict, stop: threading.Event,
           ) -> dict | None:
    """The data, the path for this CPU (its log line), then training: the report, or None when
    Ctrl-C came before training started."""
    import torch

    from ..train.autotune import auto_settings
    from ..train.pipeline import prepare_data, train_to_file

    split = prepare_data(settings.data, seed=settings.seed, batch_size=settings.batch_size,
                         robot=ns.robot, allow_out_of_limits=ns.allow_out_of_limits,
                         log=lambda text: print(f"train: WARNING: {text}", file=sys.stderr, flush=True))
    if stop.is_set():
        return None
    settings, choice = auto_settings(settings, pinned, n_train=len(split.train))
    if settings.processes == 1:
        torch.set_num_threads(choice.path.threads)
    parallel = _parallelism(settings.processes, torch.get_num_threads())
    print(f"train: {split.source}: {len(split.train)}/{len(split.val)}/{len(split.test)} tuples "
          f"(train/val/test), {parallel}; {choice.log_line}", file=sys.stderr, flush=True)
    return train_to_file(settings, split=split, progress=not ns.no_progress, stop=stop.is_set,
                         log=lambda text: print(f"train: {text}", file=sys.stderr, flush=True),
                         robot=ns.robot)


def _summary(report: dict) -> int:
    """What was written, on stdout; the exit code (130 for a run Ctrl-C cut short)."""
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


def _check_map_choice(ns: argparse.Namespace) -> str:
    """Why --map / --all-kinds / --odd-loss do not make one request ("" when they do)."""
    if ns.all_kinds and ns.map:
        return "give --map or --all-kinds, not both"
    if not ns.all_kinds and not ns.map:
        return "one of --map or --all-kinds is required"
    if ns.all_kinds and ns.odd_loss:
        return "--all-kinds trains the (Loss) variants itself; leave out --odd-loss"
    if ns.all_kinds and ns.out.suffix == ".pt":
        return f"--all-kinds writes a folder of maps: --out {ns.out} looks like a model file"
    return ""


def _without(argv: list[str], flag: str, takes_value: bool) -> list[str]:
    """argv less `flag` (and its value): `--out X`, `--out=X` or a bare flag."""
    out, skip = [], False
    for word in argv:
        if skip:
            skip = False
        elif word == flag:
            skip = takes_value
        elif not (takes_value and word.startswith(flag + "=")):
            out.append(word)
    return out


def all_kinds_args(argv: list[str], name: str, folder: Path) -> list[str]:
    """The one-map `train` arguments of --all-kinds' map `name` (ALL_KINDS)."""
    kind, odd = ALL_KINDS[name]
    rest = _without(_without(argv, "--all-kinds", False), "--out", True)
    return [*rest, "--map", kind, *(["--odd-loss"] if odd else []), "--out", str(folder / name)]


def train_all_kinds(ns: argparse.Namespace, argv: list[str]) -> int:
    """--all-kinds: one fresh `train` process per map (TorchScript's class-name counters are per
    process, so each file repeats), then <folder>/MANIFEST.json. Stops at the first failure."""
    folder = ns.out
    folder.mkdir(parents=True, exist_ok=True)
    start = time.monotonic()
    done = {}
    for name in ALL_KINDS:
        args = all_kinds_args(argv, name, folder)
        print(f"train: --all-kinds: {shlex.join(['train', *args])}", file=sys.stderr, flush=True)
        t0, cpu0 = time.monotonic(), _children_cpu()
        rc = subprocess.run([sys.executable, "-m", "actionmap_teleop.cli.train", *args]).returncode
        if rc != 0:
            print(f"train: --all-kinds: {name} failed (exit {rc}); {len(done)} of {len(ALL_KINDS)} maps "
                  "written, no manifest", file=sys.stderr)
            return rc
        done[name] = (args, time.monotonic() - t0, _children_cpu() - cpu0)
    manifest = write_manifest(folder, {n: (shlex.join(["train", *a]), c) for n, (a, _, c) in done.items()},
                              data=ns.data, robot=ns.robot)
    times = ", ".join(f"{n} {s:.0f} s ({c:.0f} s CPU)" for n, (_, s, c) in done.items())
    print(f"train: --all-kinds: wrote {len(done)} maps and {manifest} in {time.monotonic() - start:.0f} s "
          f"({times}); trust them with mapper model_allow_list:={manifest}")
    return 0


def _children_cpu() -> float:
    """CPU seconds (user + system) of the finished child processes: a run's cost on a shared
    machine, where its wall time says more about the other jobs."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def write_manifest(folder: Path, commands: dict[str, tuple[str, float]], data: str, robot: str) -> Path:
    """<folder>/MANIFEST.json in models/MANIFEST.json's format, from the maps' reports
    (`commands`: name -> (its train command, CPU seconds of its process))."""
    from ..data.demos import file_sha256
    from ..jobs.atomic import atomic_write
    from ..train.pipeline import report_paths

    files = {}
    for name, (command, cpu) in commands.items():
        path = folder / name
        report = json.loads(report_paths(path)[0].read_text())
        kind, odd = ALL_KINDS[name]
        files[name] = {
            "sha256": file_sha256(path), "kind": kind, "odd_loss": odd,
            "lipschitz": report["request"]["lipschitz"], "command": command,
            "metrics": {k: report["metrics"][k] for k in MANIFEST_METRICS}
            | {"best_epoch": report["training"]["best_epoch"], "epochs": report["training"]["epochs_run"],
               "train_seconds": report["training"]["seconds"], "process_cpu_seconds": round(cpu, 1)},
        }
    doc = {"format": 1, "robot": robot, "data": data, "files": files}
    path = folder / "MANIFEST.json"
    text = json.dumps(doc, indent=1) + "\n"
    atomic_write(path, lambda tmp: tmp.write_text(text))
    return path


if __name__ == "__main__":  # --all-kinds runs `python -m actionmap_teleop.cli.train` per map
    raise SystemExit(main())
