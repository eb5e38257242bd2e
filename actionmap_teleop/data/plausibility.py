"""Is a joint-space data set what it claims to be: radians of this arm, sampled at this period?

Data in the wrong units train without a complaint (every value is finite and moves), and the
map then drives the arm wrongly: demos in degrees make a map 57x too fast whose direction is
off, a period given in milliseconds one 1000x too slow. A demonstration recorded on the arm
cannot leave its position limits or outrun its velocity limits, so those limits (the robot
profile's URDF, robot/limits.JointLimits) say what is implausible:

* positions: a joint beyond [lower, upper] by more than POSITION_MARGIN rad (encoder noise
  at a limit stays well inside it); when every value divided by 180/pi fits the limits, the
  message suggests degrees;
* velocities: the stride difference over stride x sample_period seconds above
  VELOCITY_MARGIN x the joint's velocity limit (too fast: a period too short);
* the sample period: outside [MIN_PERIOD, MAX_PERIOD] (joint-state streams run at 1 Hz to
  10 kHz; 10 usually means milliseconds or a rate in Hz), or demos whose fastest joint never
  reaches SLOW_FRACTION of its velocity limit (a period too long). Data that do not move at
  all are left to train.pipeline.check_trainable ("do not move").

What applies per source (train.sources): `npz:` and `bags:` data get every check (their
units and period come from the user or the recorder); `scripted-cup` too (made here, within
the limits). RoboTasks9 in joint space gets the position, period and slow checks but not the
velocity one: its 60 Hz is the data set loader's assumption and the IK joint paths of 6 of its
9 tasks reach 2-4.4x the Panda's velocity limits as published (the mapper's velocity clamp
bounds such maps). Pose-space data (robotasks9-pose, the planar reaching sets of eval) have no
joint limits: only the checks of data.demos (finite, consistent, positive period) and of
train.pipeline (float32 range, motion) apply.

ROS-free: `implausibilities` returns the problems as sentences; train.pipeline.prepare_data
refuses the data with the first one (exit 2) unless `--allow-out-of-limits`, which trains and
logs every one as a warning.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..robot.limits import JointLimits
from .demos import Demonstrations

POSITION_MARGIN = 0.05  # rad beyond a limit (~3 deg): more than a joint at its stop reads
VELOCITY_MARGIN = 1.25  # x the velocity limit: finite differences of noisy or resampled samples
MIN_PERIOD = 1e-4  # s (10 kHz)
MAX_PERIOD = 1.0  # s (1 Hz)
SLOW_FRACTION = 0.01  # the fastest joint of all demos below 1 % of its limit: a period too long
DEGREES = 180.0 / math.pi
STILL = 1e-6  # rad per stride: no motion at all, which check_trainable reports


def implausibilities(
    demos: Demonstrations, limits: JointLimits, *, stride: int, names: Sequence[str] | None = None,
    velocity: bool = True,
) -> list[str]:
    """Why `demos` (columns in `limits`' joint order, names in demos.joint_names) cannot be
    radians of this arm at demos.sample_period; [] when they can. `names` labels the demos
    (npz members, bag folders) in the messages; `velocity` False skips the velocity check."""
    problems = _period(demos)
    problems += _positions(demos, limits, names)
    speeds = [_speeds(t, stride, demos.sample_period) for t in demos.trajectories]
    if velocity:
        problems += _too_fast(demos, limits, speeds, stride, names)
    problems += _too_slow(demos, limits, speeds, stride)
    return problems


def _label(i: int, names: Sequence[str] | None) -> str:
    return f"demo {i} ({names[i]})" if names is not None and i < len(names) else f"demo {i}"


def _joint(demos: Demonstrations, j: int) -> str:
    return demos.joint_names[j] if demos.joint_names else f"column {j}"


def _fits_degrees(demos: Demonstrations, limits: JointLimits) -> bool:
    """Every value, read as degrees, within the limits (with the margin)."""
    data = demos.stacked() / DEGREES
    inside = (data >= limits.lower - POSITION_MARGIN) & (data <= limits.upper + POSITION_MARGIN)
    return bool(inside.all())


def _positions(demos: Demonstrations, limits: JointLimits, names: Sequence[str] | None) -> list[str]:
    for i, traj in enumerate(demos.trajectories):
        beyond = np.maximum(limits.lower - traj, traj - limits.upper)  # > 0 outside
        worst = np.unravel_index(int(np.argmax(beyond)), beyond.shape)
        if beyond[worst] <= POSITION_MARGIN:
            continue
        t, j = int(worst[0]), int(worst[1])
        hint = ("; the values fit degrees (all within the limits once divided by 57.3): give radians, "
                "e.g. np.radians(q)") if _fits_degrees(demos, limits) else ""
        return [f"{_label(i, names)}: joint {_joint(demos, j)} reaches {traj[t, j]:.4g} at sample {t}, "
                f"outside its limits [{limits.lower[j]:.4g}, {limits.upper[j]:.4g}] rad by more than "
                f"{POSITION_MARGIN:g} rad{hint}"]
    return []


def _speeds(traj: np.ndarray, stride: int, period: float) -> np.ndarray:
    """|x_{t+stride} - x_t| / (stride x period) per sample and joint (rad/s)."""
    if traj.shape[0] <= stride:
        return np.zeros((0, traj.shape[1]))
    return np.abs(traj[stride:] - traj[:-stride]) / (stride * period)


def _too_fast(demos: Demonstrations, limits: JointLimits, speeds: list[np.ndarray], stride: int,
              names: Sequence[str] | None) -> list[str]:
    for i, v in enumerate(speeds):
        if v.size == 0:
            continue
        ratio = v / limits.velocity
        t, j = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
        if ratio[t, j] <= VELOCITY_MARGIN:
            continue
        peak = float(ratio.max())
        within = demos.sample_period * peak
        hint = f"; is sample_period right? within the limits it would be {within:.3g} s or more"
        return [f"{_label(i, names)}: joint {_joint(demos, int(j))} moves at {v[t, j]:.4g} rad/s at "
                f"sample {int(t)} ({stride}-sample stride, sample_period {demos.sample_period:g} s), "
                f"{peak:.3g}x its velocity limit {limits.velocity[j]:.4g} rad/s "
                f"(at most {VELOCITY_MARGIN:g}x){hint}"]
    return []


def _too_slow(demos: Demonstrations, limits: JointLimits, speeds: list[np.ndarray], stride: int) -> list[str]:
    peaks = [v.max(axis=0) for v in speeds if v.size]
    if not peaks:
        return []
    peak = np.max(peaks, axis=0)
    if float((peak * stride * demos.sample_period).max()) < STILL:
        return []  # no motion at all: check_trainable's "do not move"
    fraction = float((peak / limits.velocity).max())
    if fraction >= SLOW_FRACTION:
        return []
    return [f"the demos never move faster than {fraction:.2g}x the velocity limits (fastest joint "
            f"{float(peak.max()):.3g} rad/s; a recording on the arm reaches {SLOW_FRACTION:g}x) over "
            f"{_durations(demos)}: is sample_period {demos.sample_period:g} s too long (they would reach "
            f"{SLOW_FRACTION:g}x at {demos.sample_period * fraction / SLOW_FRACTION:.3g} s or less)?"]


def _durations(demos: Demonstrations) -> str:
    seconds = [t.shape[0] * demos.sample_period for t in demos.trajectories]
    lo, hi = min(seconds), max(seconds)
    return f"{lo:.3g} s" if math.isclose(lo, hi) else f"{lo:.3g}-{hi:.3g} s per demo"


def _period(demos: Demonstrations) -> list[str]:
    p = demos.sample_period
    if MIN_PERIOD <= p <= MAX_PERIOD:
        return []
    hint = " (in milliseconds, or a rate in Hz?)" if p > MAX_PERIOD else ""
    return [f"sample_period {p:g} s ({1 / p:.3g} Hz) makes the demos last {_durations(demos)}; joint "
            f"recordings are sampled every {MIN_PERIOD:g}-{MAX_PERIOD:g} s{hint}"]
