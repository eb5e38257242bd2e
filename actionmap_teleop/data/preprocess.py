"""Demonstrations -> training tuples (x, ẋ), split and normalised (METHOD.md §2).

Order of operations, per trajectory: EMA smoothing (γ = 0.2) before anything else, when
the data set's source calls for it (SOURCE_EMA: our own joint-sensor recordings and the
demos we generate, not the published RoboTasks9 samples; `gamma=None`: no EMA), then
finite differences over a stride of 3 samples paired with the state at the start of the
stride (ẋ_t = x_{t+3} − x_t, for every t). Tuples of one task are then split 90/5/5 with a
fixed seed. METHOD.md splits *tuples* (the default, split_by="tuples"): neighbouring
tuples of one demo land in different parts, so validation/test measure interpolation
within demos. split_by="trajectories" keeps whole demos together (a harder, held-out-demo
test). Normalisation statistics come from the training part only.

ẋ is "difference per stride" (units of x per stride·sample_period seconds); TupleSplit
records both so a deployed map can convert to rad/s (`velocity_to_per_second`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from .demos import Demonstrations, dataset_fingerprint

GAMMA = 0.2
STRIDE = 3
SPLIT_FRACTIONS = (0.9, 0.05, 0.05)
BATCH_SIZE = 256
MIN_STATE_STD = 0.05  # a coordinate that barely moves in the data is not blown up by 1/std

SplitBy = Literal["tuples", "trajectories"]

# The EMA setting of a data set by its source (METHOD §2): the paper smooths its own joint-sensor
# recordings (our bags and npz recordings; the scripted cup demos and the planar reaches, made to
# stand in for them) and uses the public RoboTasks9 demonstrations as published. None: no EMA.
SOURCE_EMA: dict[str, float | None] = {
    "robotasks9": None,
    "bags": GAMMA,
    "npz": GAMMA,
    "scripted-cup": GAMMA,
    "planar": GAMMA,
}
EMA_AUTO = "auto"  # the spelling of "the source's default" (SOURCE_EMA) in settings and flags


def default_ema(source: str) -> float | None:
    """The EMA γ a data set from `source` (a SOURCE_EMA key) is preprocessed with; None: none."""
    if source not in SOURCE_EMA:
        raise ValueError(f"no EMA default for source {source!r}; known: {', '.join(SOURCE_EMA)}")
    return SOURCE_EMA[source]


def parse_ema(text: str) -> float | None:
    """'none' -> None (no smoothing), else γ in (0, 1] ('0.2'); ValueError otherwise."""
    if text.strip().lower() == "none":
        return None
    try:
        gamma = float(text)
    except ValueError:
        gamma = math.nan
    if not 0.0 < gamma <= 1.0:
        raise ValueError(f"EMA must be 'none' or a γ in (0, 1], got {text!r}")
    return gamma


def ema_label(gamma: float | None) -> str:
    """parse_ema's inverse: 'none' or '0.2' (in file names, tables and records)."""
    return "none" if gamma is None else f"{gamma:g}"


def ema(trajectory: np.ndarray, gamma: float = GAMMA) -> np.ndarray:
    """Exponential moving average along time: y_0 = x_0, y_t = γ x_t + (1 − γ) y_{t−1}."""
    if not 0.0 < gamma <= 1.0:
        raise ValueError(f"EMA gamma must be in (0, 1], got {gamma}")
    x = np.asarray(trajectory, dtype=np.float64)
    if x.ndim != 2 or x.shape[0] == 0:
        raise ValueError(f"EMA needs a (samples, dims) trajectory, got shape {x.shape}")
    y = np.empty_like(x)
    y[0] = x[0]
    for t in range(1, x.shape[0]):
        y[t] = gamma * x[t] + (1.0 - gamma) * y[t - 1]
    return y


def finite_differences(trajectory: np.ndarray, stride: int = STRIDE) -> tuple[np.ndarray, np.ndarray]:
    """States x_t and differences x_{t+stride} − x_t for every t = 0 .. T−stride−1."""
    if stride < 1:
        raise ValueError(f"stride must be >= 1, got {stride}")
    x = np.asarray(trajectory, dtype=np.float64)
    if x.ndim != 2 or x.shape[0] <= stride:
        raise ValueError(
            f"finite differences over {stride} samples need more than {stride} samples, got shape {x.shape}"
        )
    return x[:-stride].copy(), x[stride:] - x[:-stride]


def smooth(trajectory: np.ndarray, gamma: float | None) -> np.ndarray:
    """The EMA with γ, or the trajectory as it is for γ = None."""
    return np.asarray(trajectory, dtype=np.float64) if gamma is None else ema(trajectory, gamma)


def make_tuples(
    demos: Demonstrations, gamma: float | None = GAMMA, stride: int = STRIDE
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All (x, ẋ) tuples of the demonstrations (EMA-smoothed unless gamma is None), and the
    trajectory index of each row."""
    xs, xdots, which = [], [], []
    for i, traj in enumerate(demos.trajectories):
        if traj.shape[0] <= stride:
            raise ValueError(
                f"{demos.source}: trajectory {i} has {traj.shape[0]} samples; a stride of {stride} "
                f"needs more than {stride}"
            )
        x, xdot = finite_differences(smooth(traj, gamma), stride)
        xs.append(x)
        xdots.append(xdot)
        which.append(np.full(x.shape[0], i))
    return np.concatenate(xs), np.concatenate(xdots), np.concatenate(which)


@dataclass(frozen=True)
class Normalisation:
    """State z-scores and a velocity *scale* (no shift: maps are odd in the action, and a
    shifted velocity would make f(x, 0) non-zero). Fitted on the training split only."""

    state_mean: np.ndarray  # (d,)
    state_std: np.ndarray  # (d,), floored at min_state_std
    velocity_scale: float  # ẋ_n = ẋ / velocity_scale: RMS of training ẋ over all dims

    @classmethod
    def fit(cls, x: np.ndarray, xdot: np.ndarray, min_state_std: float = MIN_STATE_STD) -> Normalisation:
        scale = float(np.sqrt(np.mean(np.square(xdot))))
        return cls(
            state_mean=x.mean(axis=0),
            state_std=np.maximum(x.std(axis=0), min_state_std),
            velocity_scale=scale if scale > 0 else 1.0,
        )

    def normalise_state(self, x: np.ndarray) -> np.ndarray:
        return (np.asarray(x) - self.state_mean) / self.state_std

    def denormalise_state(self, x: np.ndarray) -> np.ndarray:
        return np.asarray(x) * self.state_std + self.state_mean

    def normalise_velocity(self, xdot: np.ndarray) -> np.ndarray:
        return np.asarray(xdot) / self.velocity_scale

    def denormalise_velocity(self, xdot: np.ndarray) -> np.ndarray:
        return np.asarray(xdot) * self.velocity_scale

    def to_dict(self) -> dict:
        return {
            "state_mean": [float(v) for v in self.state_mean],
            "state_std": [float(v) for v in self.state_std],
            "velocity_scale": float(self.velocity_scale),
        }

    @classmethod
    def from_dict(cls, d: dict) -> Normalisation:
        return cls(np.asarray(d["state_mean"], float), np.asarray(d["state_std"], float),
                   float(d["velocity_scale"]))


@dataclass(frozen=True)
class Tuples:
    """One part of a split: states, stride differences, their row in the full tuple list
    (`index`, for checking disjointness) and the trajectory each came from."""

    x: np.ndarray  # (n, d)
    xdot: np.ndarray  # (n, d)
    index: np.ndarray  # (n,) int
    trajectory: np.ndarray  # (n,) int

    def __len__(self) -> int:
        return int(self.x.shape[0])


@dataclass(frozen=True)
class TupleSplit:
    train: Tuples
    val: Tuples
    test: Tuples
    normalisation: Normalisation  # from train only
    sample_period: float  # s, of the source data
    stride: int  # samples per finite difference
    gamma: float | None  # of the EMA; None: not smoothed
    seed: int
    split_by: SplitBy
    fractions: tuple[float, float, float]
    joint_names: tuple[str, ...] | None
    source: str
    fingerprint: str  # SHA-256 of the data and every setting above: store it in model files

    @property
    def velocity_to_per_second(self) -> float:
        """Multiply a per-stride difference by this to get units per second."""
        return 1.0 / (self.stride * self.sample_period)

    def metadata(self) -> dict:
        """Everything a model file should record about its data."""
        return {
            "source": self.source,
            "fingerprint": self.fingerprint,
            "sample_period": self.sample_period,
            "stride": self.stride,
            "gamma": self.gamma,
            "seed": self.seed,
            "split_by": self.split_by,
            "fractions": list(self.fractions),
            "sizes": [len(self.train), len(self.val), len(self.test)],
            "joint_names": list(self.joint_names) if self.joint_names else None,
            "normalisation": self.normalisation.to_dict(),
        }


def _part_sizes(n: int, fractions: tuple[float, float, float], at_least_one: bool) -> tuple[int, int, int]:
    n_val = int(round(fractions[1] * n))
    n_test = int(round(fractions[2] * n))
    if at_least_one:  # few trajectories: a non-empty fraction still gets one whole demo
        n_val = max(n_val, 1) if fractions[1] > 0 else 0
        n_test = max(n_test, 1) if fractions[2] > 0 else 0
    return n - n_val - n_test, n_val, n_test


def split_tuples(
    demos: Demonstrations,
    *,
    gamma: float | None = GAMMA,
    stride: int = STRIDE,
    fractions: tuple[float, float, float] = SPLIT_FRACTIONS,
    seed: int = 0,
    split_by: SplitBy = "tuples",
    min_train_tuples: int = BATCH_SIZE,
    min_state_std: float = MIN_STATE_STD,
) -> TupleSplit:
    """One task's demonstrations -> smoothed (unless gamma is None), differenced, seeded
    train/val/test tuples.

    fractions (train, val, test) must be non-negative and sum to 1; part sizes are rounded
    (val and test by round(f·n), train takes the rest). With split_by="trajectories",
    whole demos are assigned and val/test get at least one demo each when their fraction
    is positive. Raises ValueError if the training part holds fewer than min_train_tuples.
    """
    if not isinstance(demos, Demonstrations):
        raise TypeError(f"split_tuples needs Demonstrations, got {type(demos).__name__}")
    fr = tuple(float(f) for f in fractions)
    if len(fr) != 3 or any(not math.isfinite(f) or f < 0 for f in fr) or not math.isclose(sum(fr), 1.0):
        raise ValueError(f"fractions must be three non-negative numbers summing to 1, got {fractions}")
    if fr[0] <= 0:
        raise ValueError("the training fraction must be positive")
    if split_by not in ("tuples", "trajectories"):
        raise ValueError(f"split_by must be 'tuples' or 'trajectories', got {split_by!r}")

    x, xdot, which = make_tuples(demos, gamma, stride)
    rng = np.random.default_rng(seed)
    if split_by == "tuples":
        order = rng.permutation(x.shape[0])
        n_train, n_val, _ = _part_sizes(x.shape[0], fr, at_least_one=False)
        parts = [np.sort(order[:n_train]), np.sort(order[n_train:n_train + n_val]),
                 np.sort(order[n_train + n_val:])]
    else:
        n_traj = len(demos)
        n_train, n_val, n_test = _part_sizes(n_traj, fr, at_least_one=n_traj >= 3)
        if n_train < 1:
            raise ValueError(f"{demos.source}: {n_traj} trajectories are too few to split by trajectory")
        order = rng.permutation(n_traj)
        groups = [order[:n_train], order[n_train:n_train + n_val], order[n_train + n_val:]]
        parts = [np.flatnonzero(np.isin(which, g)) for g in groups]

    if parts[0].size < min_train_tuples:
        raise ValueError(
            f"{demos.source}: only {parts[0].size} training tuples (of {x.shape[0]}), fewer than "
            f"min_train_tuples={min_train_tuples} (one mini-batch); give more or longer demonstrations"
        )
    sets = [Tuples(x[p], xdot[p], p, which[p]) for p in parts]
    norm = Normalisation.fit(sets[0].x, sets[0].xdot, min_state_std)
    settings = {
        "demos": demos.fingerprint, "sample_period": demos.sample_period, "gamma": gamma, "stride": stride,
        "fractions": list(fr), "seed": seed, "split_by": split_by, "min_state_std": min_state_std,
    }
    return TupleSplit(
        train=sets[0], val=sets[1], test=sets[2], normalisation=norm,
        sample_period=demos.sample_period, stride=stride, gamma=gamma, seed=seed, split_by=split_by,
        fractions=fr, joint_names=demos.joint_names, source=demos.source,
        fingerprint=dataset_fingerprint(list(demos.trajectories), settings),
    )
