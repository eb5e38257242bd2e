"""Small joint-space data sets as .npz files for the `train` tests (`npz:` data source)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from actionmap_teleop.robot.panda import READY_POSE


def smooth_demos(n_demos: int = 6, samples: int = 300, seed: int = 0) -> list[np.ndarray]:
    """Joint trajectories near READY_POSE: a sum of two slow sinusoids per joint (100 Hz)."""
    rng = np.random.default_rng(seed)
    t = np.arange(samples)[:, None] * 0.01
    demos = []
    for _ in range(n_demos):
        amp, freq, phase = rng.uniform(0.05, 0.3, (3, 2, 7))
        q = READY_POSE + sum(amp[i] * np.sin(2 * np.pi * freq[i] * t + 6 * phase[i]) for i in range(2))
        demos.append(q)
    return demos


def write_npz(path: Path, demos: list[np.ndarray], sample_period: float | None = 0.01) -> str:
    """Write demos (and sample_period) as an .npz; returns the --data string for it."""
    arrays = {f"demo_{i}": d for i, d in enumerate(demos)}
    if sample_period is not None:
        arrays["sample_period"] = np.array(sample_period)
    np.savez(path, **arrays)
    return f"npz:{path}"
