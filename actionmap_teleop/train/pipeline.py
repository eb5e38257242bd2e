"""Data source -> checked training tuples -> trained map file + JSON report + loss-curve PNG.

The `train` executable (cli/train.py) is a thin shell around `train_to_file`; the
bundled maps (scripts/make_bundled_maps.py) are made by the same function. Steps:

1. `prepare_data`: load the --data source (train.sources), refuse bad input before any
   training (missing or empty data set, NaN/Inf, inconsistent joint counts, non-joint
   data, fewer training tuples than one mini-batch, no validation tuples), then METHOD §2
   preprocessing (EMA, stride-3 differences, seeded 90/5/5 split).
2. `train_to_file`: maps.training.train_map (the fast loop) with a progress bar, stopping
   early when `stop()` turns true (Ctrl-C in the CLI) or on KeyboardInterrupt; the best
   validation checkpoint is exported (written beside the target, validated, then moved
   into place so an interrupted run never leaves half a file).
3. `map_metrics` on the test split, and the report `<stem>.report.json` and
   `<stem>.loss.png` next to the model.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from ..data.demos import Demonstrations, file_sha256
from ..data.preprocess import TupleSplit, split_tuples
from ..maps.lipschitz import max_jacobian_norm
from ..maps.losses import oddness_residual
from ..maps.model_file import ActionMap, export_map, load_map
from ..maps.models import KINDS
from ..maps.training import EpochStats, TrainConfig, TrainResult, train_map
from ..robot.panda import ARM_JOINTS
from .data_parallel import check_processes
from .native import covers as native_covers
from .sources import DataError, load_source, parse_source

REPORT_FORMAT = 1


@dataclass(frozen=True)
class TrainRequest:
    """One training run, as the CLI spells it (defaults: METHOD §3)."""

    data: str  # a train.sources --data string
    kind: str  # scn | scl | ae
    out: Path  # model file; the report and plot go beside it
    odd_loss: bool = False
    lipschitz: float | None = None
    epochs: int = 1000
    seed: int = 0  # network initialisation, batch order and the data split
    batch_size: int = 256
    lr: float = 1e-3
    loop: str = "fast"
    precision: str = "fp32"  # TrainConfig.matmul_precision: "bf16" for the fast loop's mixed precision
    processes: int = 1  # TrainConfig.processes: > 1 splits each mini-batch over processes (1 thread each)
    native: bool = False  # TrainConfig.native: SCN's step and Adam in C++
    jacobian_steps: int = 50  # gradient-ascent steps for the ‖∂f/∂x‖ estimate
    command: str = ""  # recorded in the report

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"unknown map kind {self.kind!r}; expected one of {', '.join(KINDS)}")
        if self.precision not in ("fp32", "bf16"):
            raise ValueError(f"unknown precision {self.precision!r}; expected fp32 or bf16")
        check_processes(self.processes)
        if (self.processes > 1 or self.native) and self.loop != "fast":
            raise ValueError("more than one process and the native step need the fast loop")
        if self.native and not native_covers(self.kind, self.odd_loss, self.precision):
            raise ValueError("--native covers SCN maps, in fp32")
        if self.epochs < 1 or self.batch_size < 1:
            raise ValueError("epochs and batch size must be at least 1")
        if not (math.isfinite(self.lr) and self.lr > 0):
            raise ValueError(f"learning rate must be a positive number, got {self.lr}")
        if self.lipschitz is not None and not (math.isfinite(self.lipschitz) and self.lipschitz > 0):
            raise ValueError(f"--lipschitz must be a positive number, got {self.lipschitz}")


def report_paths(out: Path | str) -> tuple[Path, Path]:
    """(JSON report, PNG plot) beside the model file: scn.pt -> scn.report.json, scn.loss.png."""
    out = Path(out)
    stem = out.name[: -len(out.suffix)] if out.suffix else out.name
    return out.with_name(stem + ".report.json"), out.with_name(stem + ".loss.png")


# ---------------------------------------------------------------------------- data


def prepare_data(
    data: str | Demonstrations, *, seed: int = 0, batch_size: int = 256, joint_space: bool = True
) -> TupleSplit:
    """Checked, preprocessed and split tuples; DataError (with the reason) for unusable data."""
    if isinstance(data, Demonstrations):
        demos, label = data, data.source
    else:
        src = parse_source(data)
        if joint_space and not src.joint_space:
            raise DataError(
                f"--data {data!r}: pose-space data make a map of end-effector poses, which cannot "
                "drive the robot; use robotasks9:<dir>/<task> (the same task in joint space via IK)"
            )
        demos, label = load_source(src), data
    if joint_space and demos.joint_names != tuple(ARM_JOINTS):
        raise DataError(
            f"--data {label!r}: columns {demos.joint_names or f'({demos.dim} unnamed)'} are not the "
            f"Panda's arm joints {', '.join(ARM_JOINTS)}"
        )
    try:
        split = split_tuples(demos, seed=seed, min_train_tuples=batch_size)
    except ValueError as err:
        raise DataError(f"--data {label!r}: {err}") from err
    if len(split.val) == 0:
        raise DataError(
            f"--data {label!r}: too few tuples ({len(split.train)}) to hold out a validation split")
    return split


# ---------------------------------------------------------------------------- training


class _Progress:
    """A tqdm bar over epochs showing the running train and validation loss."""

    def __init__(self, total: int, label: str, enabled: bool) -> None:
        self.bar = None
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc=label, unit="epoch", mininterval=0.5, dynamic_ncols=True)

    def update(self, s: EpochStats) -> None:
        if self.bar is not None:
            self.bar.set_postfix_str(
                f"train {s.train_loss:.4g}  val {s.val_loss:.4g}  best {s.best_val_loss:.4g}", refresh=False)
            self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def train_to_file(
    request: TrainRequest,
    *,
    split: TupleSplit | None = None,
    progress: bool = True,
    stop: Callable[[], bool] | None = None,
) -> dict[str, Any]:
    """Train, export the best-validation map to request.out, write report + plot; returns the report.

    `split` skips loading (give prepare_data's result); `stop()` is polled after every
    epoch and ends training early (the best model so far is exported, report says
    interrupted). Raises DataError before training for bad data, and KeyboardInterrupt if
    interrupted before one epoch finished (nothing is written then).
    """
    split = split if split is not None else prepare_data(request.data, seed=request.seed,
                                                         batch_size=request.batch_size)
    cfg = TrainConfig(epochs=request.epochs, batch_size=request.batch_size, lr=request.lr, seed=request.seed,
                      odd_loss=request.odd_loss, lipschitz=request.lipschitz, loop=request.loop,
                      matmul_precision=request.precision, processes=request.processes, native=request.native)
    label = request.kind + (" (Loss)" if request.odd_loss else "")
    bar = _Progress(request.epochs, label, progress)
    stopped = False

    def on_epoch(s: EpochStats) -> bool:
        nonlocal stopped
        bar.update(s)
        if stop is not None and stop():
            stopped = True
            return False
        return True

    t0 = time.monotonic()
    try:
        tr, va = split.train, split.val
        result = train_map(request.kind, tr.x, tr.xdot, va.x, va.xdot, cfg, on_epoch=on_epoch)
    finally:
        bar.close()
    seconds = time.monotonic() - t0
    interrupted = stopped or result.interrupted

    meta = result.metadata(split.sample_period, split.stride, split.fingerprint)
    meta.training.update(epochs_run=len(result.history), interrupted=interrupted, data=request.data,
                         loop=request.loop, matmul_precision=request.precision,
                         processes=request.processes, native=request.native)
    out = Path(request.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    # Written under its final name in a scratch folder beside it (the archive's inner folder
    # is named after the file), then moved into place: a stopped run never leaves half a file.
    with tempfile.TemporaryDirectory(dir=out.parent, prefix=".train-") as scratch:
        os.replace(export_map(result.decoder, meta, Path(scratch) / out.name), out)
    amap = load_map(out)

    metrics = map_metrics(result, split, amap, jacobian_steps=request.jacobian_steps)
    report = {
        "format": REPORT_FORMAT,
        "model": out.name,
        "sha256": file_sha256(out),
        "command": request.command,
        "request": {k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(request).items()},
        "data": {
            "source": request.data,
            "description": split.source,
            "fingerprint": split.fingerprint,
            "trajectories": 1 + int(
                np.concatenate([p.trajectory for p in (split.train, split.val, split.test)]).max()),
            "sample_period": split.sample_period,
            "stride": split.stride,
            "gamma": split.gamma,
            "tuples": {"train": len(split.train), "val": len(split.val), "test": len(split.test)},
        },
        "training": {
            "epochs": request.epochs,
            "epochs_run": len(result.history),
            "best_epoch": result.best_epoch,
            "interrupted": interrupted,
            "seconds": round(seconds, 2),
            "seconds_per_epoch": round(seconds / max(1, len(result.history)), 4),
            "torch_threads": 1 if request.processes > 1 else torch.get_num_threads(),
            "processes": request.processes,
            "native": request.native,
            "loop": request.loop,
            "matmul_precision": request.precision,
        },
        "metrics": metrics,
        "history": {
            "train_loss": [h.train_loss for h in result.history],
            "val_loss": [h.val_loss for h in result.history],
            "val_reconstruction": [h.val_reconstruction for h in result.history],
        },
    }
    json_path, png_path = report_paths(out)
    json_path.write_text(json.dumps(report, indent=1, allow_nan=False) + "\n")
    plot_losses(result, png_path, title=f"{label} on {request.data}")
    report["files"] = {"model": str(out), "report": str(json_path), "plot": str(png_path)}
    return report


# ---------------------------------------------------------------------------- metrics and plot


def map_metrics(result: TrainResult, split: TupleSplit, amap: ActionMap, jacobian_steps: int = 50) -> dict:
    """The figures to report for a trained map (test split; validation if the test split is empty).

    test_mse: mean squared error per coordinate of the DEPLOYED map (through the file, SCL
    with Gram–Schmidt columns) in the data's units per stride (rad² for joints);
    test_relative_error: Σ‖ẋ − ẋ̂‖² / Σ‖ẋ‖² of the same; lipschitz_bound (L) and
    max_jacobian_norm (gradient ascent, a lower estimate) are in normalised units for
    ‖a‖ <= the encoder's largest action; oddness_residual E = max ‖f(x, −a) + f(x, a)‖
    (normalised units, encoder actions; 0 for SCN and SCL by construction).
    """
    part = split.test if len(split.test) else split.val
    a_joy = result.joystick_actions(part.x, part.xdot)
    err = amap.batch(part.x, a_joy) - part.xdot
    mse = float(np.mean(err**2))
    n = result.normalisation
    xn = torch.as_tensor(n.normalise_state(part.x), dtype=torch.float32)
    xdn = torch.as_tensor(n.normalise_velocity(part.xdot), dtype=torch.float32)
    with torch.no_grad():
        a = result.encoder(xn, xdn)
    states = xn[torch.linspace(0, len(xn) - 1, min(32, len(xn))).long()]
    best = result.history[result.best_epoch - 1] if result.best_epoch else None
    return {
        "val_loss": result.best_val_loss,
        "val_reconstruction": best.val_reconstruction if best else None,
        "test_mse": mse,
        "log10_test_mse": math.log10(mse) if mse > 0 else None,
        "test_relative_error": float(np.sum(err**2) / max(np.sum(part.xdot**2), 1e-30)),
        "oddness_residual": oddness_residual(result.decoder, xn, a),
        "lipschitz_target": result.config.lipschitz,
        "lipschitz_bound": result.lipschitz_bound,
        "max_jacobian_norm": max_jacobian_norm(result.decoder, states, result.encoder_action_norm,
                                               steps=jacobian_steps),
        "parameter_count": amap.parameter_count,
        "action_scale": result.action_scale,
        "encoder_action_norm": result.encoder_action_norm,
    }


def plot_losses(result: TrainResult, path: Path | str, title: str = "") -> Path:
    """Train and validation loss per epoch (log scale), best epoch marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    epochs = [h.epoch for h in result.history]
    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=100)
    ax.plot(epochs, [h.train_loss for h in result.history], label="train (mean over the epoch)")
    ax.plot(epochs, [h.val_loss for h in result.history], label="validation")
    if result.best_epoch:
        ax.axvline(result.best_epoch, color="grey", linestyle=":", label=f"best epoch {result.best_epoch}")
    ax.set_yscale("log")
    ax.set_xlabel("epoch")
    ax.set_ylabel("objective (normalised units)")
    ax.set_title(title, fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path)
    plt.close(fig)
    return path
