"""What the simulated user does with the stick, given the grip point's target.

- `GreedyMapPolicy` (METHOD §6's simulated user): sample K actions a ~ N(0, I) scaled to
  the action norm (plus a = 0 and the previous choice), predict where each takes the arm
  through the loaded map over a short look-ahead, q' = q + ν f(q, a) (the same velocity the
  mapper commands: `MapCommand`'s speed scale, AE zero offset and velocity limits), and
  choose the one whose grip-point pose is closest to the target:
  ‖p* − p(q')‖² + w² ‖log(R(q')ᵀ R*)‖².
- `ModeSwitchingPolicy`: the 6-D error of the hand to where it must be for the grip point
  to reach the target (mode_switch's twists act at the profile's hand frame, the Panda's
  hand); each mode's share of it
  is the squared error in its two DOFs; it wants the mode with the largest share (switching
  only when that is clearly larger than the current mode's: hysteresis) and deflects the
  stick along the error's projection on the current mode's two axes, proportionally.

Both take the arm's robot profile (None: the Panda): its grip point, hand frame, limits and home.
Both return the values the interface should receive (the action, or the two stick values
after the dead zone); `StickModel` turns them into Joy axes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from actionmap_teleop.cartesian.modes import MODES, Mode
from actionmap_teleop.maps.model_file import ActionMap
from actionmap_teleop.robot.profile import RobotProfile, default_profile
from actionmap_teleop.sim_user.plan import Target, grip_kinematics, rotation_error, rotation_errors


def pose_costs(
    positions: np.ndarray, rotations: np.ndarray, target: Target, rotation_weight: float
) -> np.ndarray:
    """(k max(‖p* − p‖ − slack, 0))² + w² ‖rotation error‖² for (N, 3) positions and (N, 3, 3)
    rotations: w in m per rad; the target's own slack, position weight k and rotation factor
    (the pour: keep over the container, tip)."""
    dp = np.maximum(np.linalg.norm(target.position - positions, axis=1) - target.slack, 0.0)
    dp *= target.position_weight
    dr = rotation_errors(rotations, target.rotation)
    w = rotation_weight * target.rotation_weight
    return dp * dp + w**2 * np.einsum("ij,ij->i", dr, dr)


@dataclass(frozen=True)
class GreedyConfig:
    samples: int = 48  # K random actions per decision
    horizon: float = 0.6  # s of look-ahead ν
    steps: int = 4  # Euler steps of the look-ahead, each scored (1: METHOD's q + ν f(q, a))
    action_norm: float = 1.0  # the largest action the user gives (the stick's full deflection: 1)
    rotation_weight: float = 0.3  # m per rad in the cost
    speed_scale: float = 1.0  # the mapper's speed_scale
    zero_offset: bool = True  # the mapper's zero_offset (AE: subtract f(q, 0))


class GreedyMapPolicy:
    """Chooses the action through the map, greedily over a short look-ahead."""

    def __init__(self, action_map: ActionMap, config: GreedyConfig | None = None,
                 profile: RobotProfile | None = None) -> None:
        self.map = action_map
        self.config = c = config or GreedyConfig()
        if c.samples < 1 or c.horizon <= 0 or c.action_norm <= 0 or c.steps < 1:
            raise ValueError(f"need samples >= 1, horizon > 0 and action_norm > 0, got {c}")
        profile = profile or default_profile()
        self.kin = grip_kinematics(profile)
        self.limits = profile.joint_limits()
        meta = action_map.metadata
        self.n = meta.action_dim
        self._per_second = 1.0 / (meta.stride * meta.sample_period)
        self._subtract_zero = c.zero_offset and meta.kind == "ae"
        self.previous = np.zeros(self.n)

    def candidates(self, rng: np.random.Generator) -> np.ndarray:
        """(K + 2, n): K random actions a ~ N(0, I) rescaled: half at the full norm (direction
        only), half to a uniform radius in the ball; then a = 0 and the previous choice."""
        c = self.config
        z = rng.standard_normal((c.samples, self.n))
        z /= np.maximum(np.linalg.norm(z, axis=1, keepdims=True), 1e-12)
        radius = np.ones((c.samples, 1))
        half = c.samples // 2
        radius[half:, 0] = rng.uniform(0.0, 1.0, c.samples - half) ** (1.0 / self.n)
        return np.vstack([z * radius * c.action_norm, np.zeros(self.n), self.previous])

    def velocity(self, Q: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """(K, n_joints) joint velocities (rad/s) the mapper commands for states Q and actions."""
        clipped = self.map.clip_actions(actions)
        if self._subtract_zero:  # f(q, a) - f(q, 0): both halves in one call of the module
            both = self.map.batch(np.vstack([Q, Q]), np.vstack([clipped, np.zeros_like(clipped)]))
            qdot = (both[: len(Q)] - both[len(Q):]) * self._per_second
        else:
            qdot = self.map.batch(Q, clipped) * self._per_second
        qdot *= self.config.speed_scale
        # The mapper scales a command uniformly to the velocity limits: so does the prediction.
        ratio = np.abs(qdot) / self.limits.velocity[None]
        return qdot / np.maximum(ratio.max(axis=1, keepdims=True), 1.0)

    def predict(self, q: np.ndarray, actions: np.ndarray, horizon: float | None = None) -> np.ndarray:
        """(K, n_joints) joint states after holding each action for `horizon` s (default: the
        look-ahead), in `steps` Euler steps through the map."""
        return self.rollout(q, actions, horizon)[-1]

    def rollout(self, q: np.ndarray, actions: np.ndarray, horizon: float | None = None) -> list[np.ndarray]:
        """[(K, n_joints) joint states] after each of the `steps` equal steps of the look-ahead."""
        c = self.config
        dt = (c.horizon if horizon is None else horizon) / c.steps
        Q = np.repeat(np.asarray(q, dtype=float)[None], len(actions), axis=0)
        out = []
        for _ in range(c.steps):
            Q = self.limits.clamp_position(Q + dt * self.velocity(Q, actions))
            out.append(Q)
        return out

    def extrapolate(self, q: np.ndarray, segments: list[tuple[np.ndarray, float]]) -> np.ndarray:
        """Where the arm is now by the user's internal model: q as last seen, moved on by the
        actions given since ((action, seconds) in order), so the reaction delay is bridged."""
        q = np.asarray(q, dtype=float).copy()
        for a, dt in segments:
            if dt > 0.0 and np.any(a):
                q = self.limits.clamp_position(q + dt * self.velocity(q[None], np.asarray(a)[None])[0])
        return q

    def choose(self, q: np.ndarray, target: Target, rng: np.random.Generator) -> np.ndarray:
        """The candidate whose look-ahead comes closest to the target at any of its steps
        (holding an action a little longer or shorter is the user's to decide next time)."""
        actions = self.candidates(rng)
        costs = np.full(len(actions), np.inf)
        w = self.config.rotation_weight
        for Q in self.rollout(q, actions):
            poses = [self.kin.forward(qk) for qk in Q]
            positions, rotations = np.array([p for p, _ in poses]), np.array([r for _, r in poses])
            costs = np.minimum(costs, pose_costs(positions, rotations, target, w))
        best = actions[int(np.argmin(costs))]
        self.previous = best.copy()
        return best


@dataclass(frozen=True)
class ModeConfig:
    hysteresis: float = 2.0  # switch when another mode's share is this many times the current one's
    gain: float = 2.0  # 1/s: stick = gain · error / speed (proportional)
    action_norm: float = 1.0  # the stick vector's largest norm
    rotation_weight: float = 0.1  # m per rad when comparing shares
    scale_linear: float = 0.1  # mode_switch's speeds at full deflection
    scale_angular: float = 0.5


class ModeSwitchingPolicy:
    """The mode-switching user: which mode it wants and the stick for the current one."""

    def __init__(self, config: ModeConfig | None = None, profile: RobotProfile | None = None) -> None:
        self.config = config or ModeConfig()
        profile = profile or default_profile()
        self.hand = profile.kinematics()  # mode_switch's twists are at the hand frame
        self.grip = grip_kinematics(profile)
        home = profile.home_pose()
        ph, rh = self.hand.forward(home)
        pg, _ = self.grip.forward(home)
        self.offset = rh.T @ (pg - ph)  # grip point in the hand frame (fixed)

    def error(self, q: np.ndarray, target: Target) -> np.ndarray:
        """6-D error (m, rad; base frame) from the hand to the hand pose that puts the grip
        point on the target."""
        p, r = self.hand.forward(q)
        p_star = target.position - target.rotation @ self.offset
        return np.concatenate([p_star - p, rotation_error(r, target.rotation)])

    def shares(self, error: np.ndarray) -> dict[Mode, float]:
        w = np.array([1.0, 1.0, 1.0] + [self.config.rotation_weight] * 3)
        e = error * w
        return {m: float(sum(e[i] ** 2 for i in m.dofs)) for m in MODES}

    def wanted_mode(self, error: np.ndarray, current: Mode, tolerance: tuple[float, float],
                    tip_last: bool = False) -> Mode:
        """The mode to be in: the current one unless another reduces the error clearly more.
        `tolerance` (m, rad): a mode whose DOFs are all within it has nothing left to do.
        `tip_last` (the pour): translate until the hand is in place, then tip. Tipping first
        turns the hand about itself and swings the grip point, and the cup's lip, up to 9 cm
        out: a CI run poured 15 % of the contents over the container's wall so."""
        shares = self.shares(error)
        if tip_last and any(abs(e) > tolerance[0] for e in error[:3]):
            shares = {m: v for m, v in shares.items() if not m.is_rotation}
            if current not in shares:
                return max(shares, key=shares.get)
        best = max(shares, key=shares.get)
        if self._settled(error, current, tolerance):
            return best if not self._settled(error, best, tolerance) else current
        if shares[best] > self.config.hysteresis * shares[current]:
            return best
        return current

    @staticmethod
    def _settled(error: np.ndarray, mode: Mode, tolerance: tuple[float, float]) -> bool:
        return all(abs(error[i]) <= (tolerance[1] if i >= 3 else tolerance[0]) for i in mode.dofs)

    def stick(self, error: np.ndarray, mode: Mode) -> np.ndarray:
        """(h, v) after the dead zone: the error's projection on the mode's two axes."""
        c = self.config
        speed = c.scale_angular if mode.is_rotation else c.scale_linear
        hv = np.array([mode.horizontal @ error, mode.vertical @ error]) * (c.gain / max(speed, 1e-9))
        hv = np.clip(hv, -1.0, 1.0)
        norm = float(np.linalg.norm(hv))
        return hv * (c.action_norm / norm) if norm > c.action_norm else hv


def mode_steps(current: Mode, wanted: Mode) -> int:
    """+k: press `next` k times; -k: `previous` k times (the shorter way round the cycle)."""
    n = len(MODES)
    forward = (MODES.index(wanted) - MODES.index(current)) % n
    return forward if forward <= n - forward else forward - n
