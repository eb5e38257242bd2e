"""A small common container for demonstrations, and the fingerprint that names a data set.

Every source of demonstrations (RoboTasks9 poses, IK-converted joints, recorded bags)
ends up as a `Demonstrations`: a list of (T_i, d) trajectories sampled at one period.
It is validated once, here, so preprocessing and training can trust it.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np


def dataset_fingerprint(arrays: Sequence[np.ndarray], settings: Mapping[str, Any] | None = None) -> str:
    """SHA-256 over the arrays (shape and float64 bytes, in order) and the settings.

    Settings are JSON-encoded with sorted keys, so the same data and settings always give
    the same string; model files store it to name the data a map was trained on.
    """
    h = hashlib.sha256()
    h.update(f"{len(arrays)} arrays;".encode())
    for arr in arrays:
        a = np.ascontiguousarray(arr, dtype=np.float64)
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    h.update(json.dumps(_jsonable(settings or {}), sort_keys=True).encode())
    return "sha256:" + h.hexdigest()


def file_sha256(path) -> str:
    """Hex SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _jsonable(value: Any) -> Any:
    """Settings as plain JSON types (tuples and arrays become lists, floats stay exact)."""
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return [_jsonable(v) for v in value.tolist()]
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def _check_period(sample_period, source: str) -> float:
    try:
        period = float(sample_period)
    except (TypeError, ValueError):
        period = math.nan
    if not (math.isfinite(period) and period > 0):
        raise ValueError(
            f"demonstrations from {source!r}: sample_period must be a positive number of seconds, "
            f"got {sample_period!r}"
        )
    return period


@dataclass(frozen=True)
class Demonstrations:
    """Trajectories of one task: each (T_i, d), finite, one shared sample period.

    joint_names names the d columns when they are joints (None for other spaces, e.g.
    RoboTasks9 poses); source says where the data came from (for logs and model files);
    fingerprint names the exact data (see dataset_fingerprint).
    """

    trajectories: tuple[np.ndarray, ...]
    sample_period: float
    joint_names: tuple[str, ...] | None
    source: str
    fingerprint: str

    def __post_init__(self) -> None:
        trajs = self.trajectories
        if trajs is None or len(trajs) == 0:
            raise ValueError(f"demonstrations from {self.source!r}: the data set is empty (no trajectories)")
        checked = []
        dim = None
        for i, traj in enumerate(trajs):
            a = np.asarray(traj)
            if not np.issubdtype(a.dtype, np.number) or np.issubdtype(a.dtype, np.complexfloating):
                raise ValueError(f"demonstrations from {self.source!r}: trajectory {i} is not real numbers")
            a = np.array(a, dtype=np.float64)  # own copy: the container is immutable
            if a.ndim != 2:
                raise ValueError(
                    f"demonstrations from {self.source!r}: trajectory {i} has shape {a.shape}, "
                    "expected (samples, dims)"
                )
            if a.shape[0] == 0:
                raise ValueError(f"demonstrations from {self.source!r}: trajectory {i} is empty")
            if dim is None:
                dim = a.shape[1]
            elif a.shape[1] != dim:
                raise ValueError(
                    f"demonstrations from {self.source!r}: inconsistent joint counts: trajectory 0 has "
                    f"{dim} columns, trajectory {i} has {a.shape[1]}"
                )
            bad = ~np.isfinite(a)
            if bad.any():
                t, j = np.argwhere(bad)[0]
                raise ValueError(
                    f"demonstrations from {self.source!r}: trajectory {i} holds {int(bad.sum())} NaN/Inf "
                    f"values (first at sample {t}, column {j})"
                )
            a.setflags(write=False)
            checked.append(a)
        if dim == 0:
            raise ValueError(f"demonstrations from {self.source!r}: trajectories have no columns")
        period = _check_period(self.sample_period, self.source)
        names = self.joint_names
        if names is not None:
            names = tuple(names)
            if len(names) != dim:
                raise ValueError(
                    f"demonstrations from {self.source!r}: {len(names)} joint names for {dim} columns"
                )
        object.__setattr__(self, "trajectories", tuple(checked))
        object.__setattr__(self, "joint_names", names)
        object.__setattr__(self, "sample_period", period)

    @classmethod
    def from_arrays(
        cls,
        trajectories: Sequence[np.ndarray] | np.ndarray,
        sample_period: float,
        *,
        joint_names: Sequence[str] | None = None,
        source: str = "arrays",
        settings: Mapping[str, Any] | None = None,
    ) -> Demonstrations:
        """Build from arrays (a list of (T_i, d) or one (N, T, d) array), fingerprinting them."""
        if trajectories is None:
            raise ValueError(f"demonstrations from {source!r}: no data (None)")
        trajs = list(trajectories)
        if not trajs:
            raise ValueError(f"demonstrations from {source!r}: the data set is empty (no trajectories)")
        meta = {"sample_period": _check_period(sample_period, source), "joint_names": list(joint_names or [])}
        meta.update(settings or {})
        fp = dataset_fingerprint([np.asarray(t, dtype=np.float64) for t in trajs], meta)
        return cls(tuple(trajs), sample_period, tuple(joint_names) if joint_names else None, source, fp)

    @property
    def dim(self) -> int:
        return int(self.trajectories[0].shape[1])

    @property
    def num_samples(self) -> int:
        return int(sum(t.shape[0] for t in self.trajectories))

    def __len__(self) -> int:
        return len(self.trajectories)

    def stacked(self) -> np.ndarray:
        """All samples of all trajectories as one (sum T_i, d) array."""
        return np.concatenate(self.trajectories, axis=0)
