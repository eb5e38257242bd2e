"""The hand's path over a run (poses and modes), summarised and plotted; ROS-free.

Filled by nodes.hand_path_recorder.HandPathRecorderNode from `/hand_pose` and the mode topic.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def quaternion_to_rpy(w: float, x: float, y: float, z: float) -> np.ndarray:
    """Roll, pitch, yaw (rad) of a unit quaternion, ZYX convention as in REP 103."""
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.array([roll, pitch, yaw])


def path_length(points: np.ndarray) -> float:
    return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1))) if len(points) > 1 else 0.0


class HandPath:
    """Hand positions with their stamps (s), the last orientation, and the modes in the order used."""

    def __init__(self) -> None:
        self.times: list[float] = []
        self.positions: list[np.ndarray] = []
        self.quaternion = (1.0, 0.0, 0.0, 0.0)  # w, x, y, z
        self.modes: list[str] = []

    def add_pose(self, t: float, position, quaternion) -> None:
        self.times.append(t)
        self.positions.append(np.asarray(position, dtype=float))
        self.quaternion = tuple(quaternion)

    def add_mode(self, mode: str) -> None:
        if not self.modes or self.modes[-1] != mode:
            self.modes.append(mode)

    def summary(self, interface: str) -> dict:
        points = np.array(self.positions) if self.positions else np.zeros((1, 3))
        return {
            "interface": interface,
            "samples": len(self.positions),
            "duration_s": (self.times[-1] - self.times[0]) if len(self.times) > 1 else 0.0,
            "distance_m": path_length(points),
            "modes": list(dict.fromkeys(self.modes)),
            "final_position": points[-1].tolist(),
            "final_rpy": quaternion_to_rpy(*self.quaternion).tolist(),
        }

    def plot(self, path: Path, title: str) -> None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        points = np.array(self.positions) if self.positions else np.zeros((1, 3))
        fig, axes = plt.subplots(1, 2, figsize=(10, 4.5))
        views = [((1, 0), ("y (m)", "x (m)")), ((0, 2), ("x (m)", "z (m)"))]
        for ax, ((i, j), labels) in zip(axes, views, strict=True):
            ax.plot(points[:, i], points[:, j], lw=1.5)
            ax.plot(points[0, i], points[0, j], "go", label="start")
            ax.plot(points[-1, i], points[-1, j], "rs", label="end")
            ax.set_xlabel(labels[0])
            ax.set_ylabel(labels[1])
            ax.set_aspect("equal", adjustable="datalim")
            ax.grid(alpha=0.3)
        axes[0].invert_xaxis()  # top view as seen from behind the robot: +y (left) on the left
        axes[0].set_title("top view")
        axes[1].set_title("side view")
        axes[0].legend()
        fig.suptitle(f"{title}: {path_length(points):.3f} m travelled")
        fig.tight_layout()
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=100)
        plt.close(fig)
