"""The planar 5-DOF reaching case of the paper: a planar arm making straight-line reaches.

A 5-link arm turning about parallel z axes moves its tip in the X–Y plane. A demo starts
at a seeded posture near REST, picks a goal in the reachable annulus, and moves the tip
along the straight segment to it with minimum-jerk timing; joints come from damped
least-squares IK on the 2-D tip position seeded with the previous sample, with a
null-space pull towards REST (the arm has 3 redundant DOF). This is a small, fully known
joint-space data set for the reversibility experiment (METHOD.md §5) and for tests.

    python -m actionmap_teleop.data.planar_arm [--demos 40] [--seed 0] [--plot planar.png]
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .demos import Demonstrations

LINKS = (0.30, 0.25, 0.20, 0.15, 0.10)  # m
JOINTS = tuple(f"planar_joint{i + 1}" for i in range(len(LINKS)))
REST = np.array([0.3, 0.6, 0.5, 0.4, 0.3])  # rad: a bent, comfortable posture
LIMIT = 2.6  # rad, every joint: keeps the arm away from folding onto itself
SAMPLE_PERIOD = 0.01  # s (100 Hz)
SOURCE = "planar_5dof_reaching"
GENERATOR_VERSION = 1


def forward(q: np.ndarray) -> np.ndarray:
    """Tip positions (..., 2) for joint angles (..., 5)."""
    angles = np.cumsum(np.asarray(q, dtype=float), axis=-1)
    links = np.asarray(LINKS)
    return np.stack([(links * np.cos(angles)).sum(-1), (links * np.sin(angles)).sum(-1)], axis=-1)


def jacobian(q: np.ndarray) -> np.ndarray:
    """∂tip/∂q (2, 5) at one posture: joint j moves every link from j on."""
    angles = np.cumsum(np.asarray(q, dtype=float))
    links = np.asarray(LINKS)
    cx, sy = links * np.cos(angles), links * np.sin(angles)
    # Reverse cumulative sums: the contribution of links j..end.
    return np.stack([-np.cumsum(sy[::-1])[::-1], np.cumsum(cx[::-1])[::-1]])


def ik_step(q: np.ndarray, target: np.ndarray, damping: float = 1e-4, null_gain: float = 0.02,
            iterations: int = 20, tolerance: float = 1e-7) -> np.ndarray:
    """Damped least squares towards `target`, a small null-space pull to REST; clipped to the limits."""
    q = np.array(q, dtype=float)
    for _ in range(iterations):
        err = target - forward(q)
        J = jacobian(q)
        JJt = J @ J.T + damping * np.eye(2)
        J_pinv = J.T @ np.linalg.inv(JJt)
        dq = J_pinv @ err + null_gain * (np.eye(len(q)) - J_pinv @ J) @ (REST - q)
        q = np.clip(q + dq, -LIMIT, LIMIT)
        if np.linalg.norm(err) < tolerance:
            break
    return q


def _min_jerk(n: int) -> np.ndarray:
    s = np.linspace(0.0, 1.0, n)
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def reach(q_start: np.ndarray, goal: np.ndarray, duration: float,
          sample_period: float = SAMPLE_PERIOD) -> tuple[np.ndarray, float]:
    """Joints (T, 5) moving the tip on the straight line to `goal`; and the worst tip error (m)."""
    start = forward(q_start)
    n = max(int(round(duration / sample_period)) + 1, 2)
    path = start + _min_jerk(n)[:, None] * (np.asarray(goal) - start)
    q = np.asarray(q_start, dtype=float)
    out = np.empty((n, len(LINKS)))
    worst = 0.0
    for t, p in enumerate(path):
        q = ik_step(q, p)
        out[t] = q
        worst = max(worst, float(np.linalg.norm(forward(q) - p)))
    return out, worst


def planar_reaching_demos(n_demos: int = 40, seed: int = 0, sample_period: float = SAMPLE_PERIOD,
                          duration: tuple[float, float] = (1.0, 2.0), max_tip_error: float = 1e-3
                          ) -> Demonstrations:
    """`n_demos` straight-line reaches (deterministic for the arguments).

    Start postures are REST plus ±0.3 rad noise; goals are uniform in the annulus of
    radii 0.35–0.85 m, at least 0.2 m from the start; a reach IK cannot follow within
    `max_tip_error` (near the limits or the workspace edge) is drawn again.
    """
    if int(n_demos) < 1:
        raise ValueError(f"n_demos must be at least 1, got {n_demos}")
    rng = np.random.default_rng(seed)
    demos: list[np.ndarray] = []
    while len(demos) < n_demos:
        q0 = np.clip(REST + rng.uniform(-0.3, 0.3, len(LINKS)), -LIMIT, LIMIT)
        start = forward(q0)
        r, phi = np.sqrt(rng.uniform(0.35**2, 0.85**2)), rng.uniform(-np.pi / 6, np.pi)
        goal = np.array([r * np.cos(phi), r * np.sin(phi)])
        if np.linalg.norm(goal - start) < 0.2:
            continue
        traj, worst = reach(q0, goal, rng.uniform(*duration), sample_period)
        if worst <= max_tip_error:
            demos.append(traj)
    settings = {"generator": f"{SOURCE} v{GENERATOR_VERSION}", "n_demos": int(n_demos), "seed": int(seed),
                "duration": list(duration), "links": list(LINKS), "rest": REST, "limit": LIMIT}
    return Demonstrations.from_arrays(demos, sample_period, joint_names=JOINTS, source=SOURCE,
                                      settings=settings)


def plot_reaches(demos: Demonstrations | Sequence[np.ndarray], path: str | Path) -> Path:
    """Tip paths of the demos (X–Y), the first one's arm drawn at start and end, to a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    trajs = demos.trajectories if isinstance(demos, Demonstrations) else demos
    fig, ax = plt.subplots(figsize=(6, 6))
    for traj in trajs:
        tip = forward(traj)
        ax.plot(tip[:, 0], tip[:, 1], linewidth=0.8)
        ax.plot(*tip[-1], "k.", markersize=3)
    for q in (trajs[0][0], trajs[0][-1]):
        angles = np.cumsum(q)
        joints = np.vstack([[0, 0], np.cumsum(np.c_[np.asarray(LINKS) * np.cos(angles),
                                                    np.asarray(LINKS) * np.sin(angles)], axis=0)])
        ax.plot(joints[:, 0], joints[:, 1], "o-", color="gray", linewidth=2, markersize=3)
    ax.set(aspect="equal", xlabel="x (m)", ylabel="y (m)", title=f"{len(trajs)} planar 5-DOF reaches")
    ax.grid(alpha=0.3)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--demos", type=int, default=40)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--plot", type=Path, help="write the tip paths to this PNG")
    args = parser.parse_args(argv)
    demos = planar_reaching_demos(args.demos, args.seed)
    print(f"{len(demos)} reaches, {demos.num_samples} samples, fingerprint {demos.fingerprint[:19]}")
    if args.plot:
        print(f"wrote {plot_reaches(demos, args.plot)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
