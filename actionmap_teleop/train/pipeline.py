"""Data source -> checked training tuples -> trained map file + JSON report + loss-curve PNG.

The `train` executable (cli/train.py) is a thin shell around `train_to_file`; the
bundled maps (scripts/make_bundled_maps.py) are made by the same function. One
train.settings.TrainSettings (checked when made) describes the run. Steps:

1. `prepare_data`: load the --data source (train.sources, which also refuses archives
   that would inflate beyond their size limit before reading them), refuse bad input
   before any training (missing or empty data set, NaN/Inf, inconsistent joint counts,
   non-joint data, values that overflow float32, fewer training tuples than one
   mini-batch, no validation tuples), then METHOD §2 preprocessing (the EMA the source
   calls for, data.preprocess.SOURCE_EMA: none for RoboTasks9, γ = 0.2 for bags, npz
   and the scripted demos; stride-3 differences; seeded 90/5/5 split), then
   `check_trainable`: no motion at all (every stride difference below MIN_MOTION) and
   values that are not finite once normalised as the loop normalises them (float32) are
   refused too.
2. `train_to_file`: train.loop.train_map (the fast loop) with a progress bar, stopping
   early when `stop()` turns true (Ctrl-C in the CLI) or on KeyboardInterrupt; a
   non-finite loss ends the run with TrainingError (nothing written). The best
   validation checkpoint is exported (written beside the target, validated, then moved
   into place so an interrupted run never leaves half a file).
3. `map_metrics` on the test split, and the report `<stem>.report.json` and
   `<stem>.loss.png` next to the model, each written atomically too (jobs.atomic). A
   run first removes the ".train-*" temporaries a killed run left in its output folder
   (only those no running `train` holds).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch

from ..data.demos import Demonstrations, file_sha256
from ..data.preprocess import EMA_AUTO, GAMMA, STRIDE, TupleSplit, default_ema, parse_ema, split_tuples
from ..jobs.atomic import atomic_write, remove_stale, scratch_dir
from ..maps.lipschitz import max_jacobian_norm
from ..maps.losses import oddness_residual
from ..maps.model_file import ActionMap, export_map, load_map, robot_record
from ..maps.models import MapConfig
from ..robot.profile import RobotProfile, load_profile
from .loop import EpochStats, TrainResult, train_map
from .settings import TrainSettings
from .sources import DataError, check_plausible, load_source, parse_source

REPORT_FORMAT = 1
# Below this (rad per stride, on every joint of every training tuple) the demonstrations do not
# move: a map trained on them would be noise scaled up by the velocity normalisation.
MIN_MOTION = 1e-6
FLOAT32_MAX = float(np.finfo(np.float32).max)


class TrainingError(RuntimeError):
    """Training went wrong on data that passed the checks (a NaN/Inf loss): nothing is written."""


def report_paths(out: Path | str) -> tuple[Path, Path]:
    """(JSON report, PNG plot) beside the model file: scn.pt -> scn.report.json, scn.loss.png."""
    out = Path(out)
    stem = out.name[: -len(out.suffix)] if out.suffix else out.name
    return out.with_name(stem + ".report.json"), out.with_name(stem + ".loss.png")


# ---------------------------------------------------------------------------- data


def prepare_data(
    data: str | Demonstrations, *, seed: int = 0, batch_size: int = 256, joint_space: bool = True,
    ema: str = EMA_AUTO, robot: RobotProfile | str = "panda", allow_out_of_limits: bool = False,
    log: Callable[[str], None] | None = None,
) -> TupleSplit:
    """Checked, preprocessed and split tuples; DataError (with the reason) for unusable data.

    robot: the arm the data are of (a profile or its name, robot/profile.py): joint-space data
    must name its arm joints, in order. ema: "auto" (the source's SOURCE_EMA default; γ = 0.2
    for Demonstrations given as such), "none" or a γ. Joint-space data beyond the arm's limits, or
    at an implausible period (data.plausibility), are refused unless allow_out_of_limits, which
    passes each reason to `log` (default: a logging warning) instead."""
    label = data.source if isinstance(data, Demonstrations) else data
    try:
        profile = robot if isinstance(robot, RobotProfile) else load_profile(robot)
    except (ValueError, FileNotFoundError, OSError) as err:
        raise DataError(f"--data {label!r}: --robot {robot}: {err}") from err
    src = None
    if isinstance(data, Demonstrations):
        demos, label, gamma = data, data.source, GAMMA
    else:
        src = parse_source(data)
        if joint_space and not src.joint_space:
            raise DataError(
                f"--data {data!r}: pose-space data make a map of end-effector poses, which cannot "
                "drive the robot; use robotasks9:<dir>/<task> (the same task in joint space via IK)"
            )
        demos, label, gamma = load_source(src, profile), data, default_ema(src.ema_source)
    if ema != EMA_AUTO:
        gamma = parse_ema(ema)
    peak = max(float(np.abs(t).max()) for t in demos.trajectories)
    if peak > FLOAT32_MAX:
        raise DataError(
            f"--data {label!r}: values up to {peak:.3g} overflow float32 (largest {FLOAT32_MAX:.3g}), "
            "the precision maps are trained in; joint angles are in radians")
    if joint_space and demos.joint_names != tuple(profile.arm_joints):
        raise DataError(
            f"--data {label!r}: columns {demos.joint_names or f'({demos.dim} unnamed)'} are not the "
            f"{_arm_name(profile)}'s arm joints {', '.join(profile.arm_joints)}"
        )
    if joint_space:
        check_plausible(demos, src, profile, label, stride=STRIDE, allow=allow_out_of_limits, log=log)
    try:
        split = split_tuples(demos, gamma=gamma, seed=seed, min_train_tuples=batch_size)
    except ValueError as err:
        raise DataError(f"--data {label!r}: {err}") from err
    if len(split.val) == 0:
        raise DataError(
            f"--data {label!r}: too few tuples ({len(split.train)}) to hold out a validation split")
    check_trainable(split, label)
    return split


def _arm_name(profile: RobotProfile) -> str:
    return "Panda" if profile.name == "panda" else profile.name


def check_trainable(split: TupleSplit, label: str) -> None:
    """DataError unless the tuples move and stay finite once normalised in float32 (as train.loop does)."""
    motion = float(np.abs(split.train.xdot).max())
    if not motion >= MIN_MOTION:
        raise DataError(
            f"--data {label!r}: the demonstrations do not move: the largest joint change over a stride of "
            f"{split.stride} samples is {motion:.3g} rad (at least {MIN_MOTION:g} needed); a map needs "
            "motion to learn from")
    n = split.normalisation
    stats = np.concatenate([n.state_mean, n.state_std, [n.velocity_scale]])
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        finite = bool(np.isfinite(stats).all())
        for part in (split.train, split.val, split.test):
            if not finite:
                break
            x = (part.x.astype(np.float32) - n.state_mean.astype(np.float32)) / n.state_std.astype(np.float32)
            xdot = part.xdot.astype(np.float32) / np.float32(n.velocity_scale)
            finite = bool(np.isfinite(x).all() and np.isfinite(xdot).all())
    if not finite:
        raise DataError(
            f"--data {label!r}: values are not finite after normalisation (state std up to "
            f"{float(n.state_std.max()):.3g}, velocity scale {n.velocity_scale:.3g}): the data are "
            "too large to train on in float32")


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
    settings: TrainSettings,
    *,
    split: TupleSplit | None = None,
    progress: bool = True,
    stop: Callable[[], bool] | None = None,
    log: Callable[[str], None] | None = None,
    robot: str = "panda",
) -> dict[str, Any]:
    """Train, export the best-validation map to settings.out, write report + plot; returns the report.

    `robot` (a profile name or YAML path, robot/profile.py): the arm the data is of; the map
    file records it (its name and chain hash) so that a mapper driving another arm refuses it.

    `split` skips loading settings.data (give prepare_data's result); `stop()` is polled
    after every epoch and ends training early (the best model so far is exported, report
    says interrupted); `log(text)` hears what is done to the files. Raises ValueError
    without settings.out, DataError before training for bad data, TrainingError when a
    loss turns NaN/Inf (training stops there), and KeyboardInterrupt if interrupted before
    one epoch finished (nothing is written in either case).
    """
    say = log or (lambda text: None)
    if settings.out is None:
        raise ValueError("train_to_file needs settings.out, the model file to write")
    if Path(settings.out).parent.is_dir():
        for stale in remove_stale(Path(settings.out).parent):
            say(f"removed {stale}, left by a killed run")
    profile = load_profile(robot)
    split = split if split is not None else prepare_data(settings.data, seed=settings.seed,
                                                         batch_size=settings.batch_size, robot=profile)
    if split.train.x.shape[1] != profile.n_joints:  # a split prepared for another arm
        raise DataError(f"--data {settings.data!r}: {split.train.x.shape[1]} joints in the data, "
                        f"{profile.n_joints} in robot {profile.name}'s arm")
    result, seconds, interrupted = _train(settings, split, progress, stop)
    out, amap = _export(result, settings, split, profile, interrupted, say)
    metrics = map_metrics(result, split, amap, jacobian_steps=settings.jacobian_steps)
    report = _report(settings, split, profile, result, out, metrics, seconds, interrupted)
    json_path, png_path = report_paths(out)
    text = json.dumps(report, indent=1, allow_nan=False) + "\n"
    atomic_write(json_path, lambda tmp: tmp.write_text(text))
    atomic_write(png_path, lambda tmp: plot_losses(result, tmp, title=f"{settings.label} on {settings.data}"))
    report["files"] = {"model": str(out), "report": str(json_path), "plot": str(png_path)}
    return report


def _train(settings: TrainSettings, split: TupleSplit, progress: bool, stop: Callable[[], bool] | None,
           ) -> tuple[TrainResult, float, bool]:
    """train_map with a progress bar and the stop poll: (result, seconds, interrupted);
    TrainingError when a loss turns non-finite."""
    bar = _Progress(settings.epochs, settings.label, progress)
    stopped = False
    diverged: EpochStats | None = None

    def on_epoch(s: EpochStats) -> bool:
        nonlocal stopped, diverged
        bar.update(s)
        if not (math.isfinite(s.train_loss) and math.isfinite(s.val_loss)):
            diverged = s
            return False
        if stop is not None and stop():
            stopped = True
            return False
        return True

    t0 = time.monotonic()
    try:
        tr, va = split.train, split.val
        # The map's state is the arm's joints (MapConfig's default: the Panda's 7).
        result = train_map(settings, tr.x, tr.xdot, va.x, va.xdot, on_epoch=on_epoch,
                           map_config=MapConfig(state_dim=tr.x.shape[1]))
    except KeyboardInterrupt:
        if diverged is None:
            raise
        result = None
    finally:
        bar.close()
    if diverged is not None:
        raise TrainingError(
            f"training diverged: at epoch {diverged.epoch} the training loss is {diverged.train_loss:.4g} "
            f"and the validation loss {diverged.val_loss:.4g}; nothing written (a smaller --lr may help: "
            f"it is {settings.lr:g})")
    return result, time.monotonic() - t0, stopped or result.interrupted


def _export(result: TrainResult, settings: TrainSettings, split: TupleSplit, profile: RobotProfile,
            interrupted: bool, say: Callable[[str], None]) -> tuple[Path, ActionMap]:
    """The best-validation map into settings.out (atomically), and the map loaded back from it."""
    meta = result.metadata(split.sample_period, split.stride, split.fingerprint,
                           joint_names=profile.arm_joints)
    meta = dataclasses.replace(meta, robot=robot_record(profile))
    meta.training.update(epochs_run=len(result.history), interrupted=interrupted, data=settings.data,
                         loop=settings.loop, matmul_precision=settings.precision,
                         processes=settings.processes, native=settings.native)
    out = Path(settings.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    # Written under its final name in a scratch folder beside it (the archive's inner folder
    # is named after the file), then moved into place: a stopped run never leaves half a file.
    with scratch_dir(out.parent) as scratch:
        say(f"exporting the best model (epoch {result.best_epoch}) to {out}")
        os.replace(export_map(result.decoder, meta, scratch / out.name), out)
    return out, load_map(out, robot=profile)


def _report(settings: TrainSettings, split: TupleSplit, profile: RobotProfile, result: TrainResult,
            out: Path, metrics: dict, seconds: float, interrupted: bool) -> dict[str, Any]:
    """The run's report (REPORT_FORMAT): request, data, training path and times, metrics, history."""
    return {
        "format": REPORT_FORMAT,
        "model": out.name,
        "sha256": file_sha256(out),
        "command": settings.command,
        "request": settings.request(),
        "data": {
            "source": settings.data,
            "robot": profile.name,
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
            "epochs": settings.epochs,
            "epochs_run": len(result.history),
            "best_epoch": result.best_epoch,
            "interrupted": interrupted,
            "seconds": round(seconds, 2),
            "seconds_per_epoch": round(seconds / max(1, len(result.history)), 4),
            "torch_threads": 1 if settings.processes > 1 else torch.get_num_threads(),
            "processes": settings.processes,
            "native": settings.native,
            "loop": settings.loop,
            "matmul_precision": settings.precision,
            "path_choice": settings.path_choice,  # why this path, when train.autotune chose it
        },
        "metrics": metrics,
        "history": {
            "train_loss": [h.train_loss for h in result.history],
            "val_loss": [h.val_loss for h in result.history],
            "val_reconstruction": [h.val_reconstruction for h in result.history],
        },
    }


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
        "lipschitz_target": result.settings.lipschitz,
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
