"""Synthetic joint-space demonstrations of planar hand motion, for the bundled maps and tests.

Made with PandaKinematics, hand orientation held, the hand moving in the horizontal plane
around its READY_POSE position: straight out-and-back strokes in 8 directions (from the
centre and from 4 offset starts) and circles both ways, with minimum-jerk timing, solved by
IK sample by sample at 100 Hz. A 2-D action learned from them roughly means planar hand
motion. `synthetic_demonstrations` returns a data.demos.Demonstrations, so the usual
pipeline (data.preprocess.split_tuples: EMA γ = 0.2, stride-3 differences, 90/5/5 split)
turns it into training tuples. Real data come from RoboTasks9 or recordings.
"""

from __future__ import annotations

import numpy as np

from ..data.demos import Demonstrations
from ..robot.panda import ARM_JOINTS, READY_POSE, PandaKinematics

SAMPLE_PERIOD = 0.01  # s (100 Hz)


def _min_jerk(n: int) -> np.ndarray:
    s = np.linspace(0.0, 1.0, n)
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def planar_paths(
    centre: np.ndarray, length: float = 0.15, offset: float = 0.1, radius: float = 0.08, stroke_s: float = 1.5
) -> list[np.ndarray]:
    """Hand positions (T, 3) at SAMPLE_PERIOD: strokes out and back, and circles, at constant height."""
    n = int(round(stroke_s / SAMPLE_PERIOD))
    s = _min_jerk(n)
    angles = np.arange(8) * np.pi / 4  # forward, diagonal, left, ... (base frame x forward, y left)
    starts = [centre] + [centre + offset * np.array([np.cos(t), np.sin(t), 0.0]) for t in angles[::2]]
    paths = []
    for start in starts:
        for t in angles:
            end = start + length * np.array([np.cos(t), np.sin(t), 0.0])
            out = start + s[:, None] * (end - start)
            paths.append(np.concatenate([out, out[::-1][1:]]))
    m = int(round(4.0 / SAMPLE_PERIOD))
    phase = 2 * np.pi * _min_jerk(m)
    for sign in (1.0, -1.0):  # counter-clockwise and clockwise, through the centre
        ring = np.stack([radius * (1 - np.cos(phase)), sign * radius * np.sin(phase), np.zeros(m)], axis=1)
        paths.append(centre + ring)
    return paths


def synthetic_demonstrations(kin: PandaKinematics | None = None) -> Demonstrations:
    """Joint trajectories (T, 7) following planar_paths, hand orientation that of READY_POSE."""
    kin = kin or PandaKinematics()
    centre, rotation = kin.forward(READY_POSE)
    demos = []
    for path in planar_paths(centre):
        q, _ = kin.ik(path[0], rotation, READY_POSE, max_iterations=500)
        traj = np.empty((len(path), 7))
        for t, p in enumerate(path):
            q, err = kin.ik(p, rotation, q)
            if err > 1e-4:
                raise RuntimeError(f"IK did not reach {p} (error {err:.2e})")
            traj[t] = q
        demos.append(traj)
    return Demonstrations.from_arrays(
        demos, SAMPLE_PERIOD, joint_names=ARM_JOINTS, source="synthetic planar hand motions (maps/demos.py)"
    )
