"""Scripted demonstrations of the user-study task in our scene, as joint trajectories of any arm.

The task (config/scene.yaml): from the home pose, reach the cup standing on the blue box,
grasp it, lift it, carry it over the red container and tilt the hand to pour, untilt,
carry it over the green bin and lower it a little to release. These demos train the
bundled action maps, so the package needs no external data.

Any arm with a robot profile (robot/profile.py; default the Panda) and a gripper the sim
simulates: `make_cup_demos(..., profile="ur5")` uses that arm's kinematics at its grasp point
(profile.GRASP_FRAME; the Panda keeps its profile's grasp frame), its home pose, joints and limits, the
scene placed for it (sim/scene.py load_scene_for: the xArm7's at 0.9 scale) and
PandaSim(profile=...) for the collision checks. The Panda's demos are bit-identical to those
made before profiles existed (their fingerprint did not change).

How a demo is made:
- Via-points are poses of the grip point (the Panda's between the fingertips) taken
  from the scene config, not hard-coded: heights follow from the objects' tops and the
  cup's height. The hand points down (as at home) except while pouring, when it
  rotates about a horizontal axis through the grip point (so the cup stays over the
  container).
- Human-like variation from one seeded generator: segment durations ±20 %, via-point
  offsets (±1.5 cm; ±0.5 cm at the cup so the palm stays clear of it), a sideways bow
  of the longer moves, the pour angle (65-85°), and a small tremor (low-pass filtered
  noise, ~1 mm RMS, zero-phase so it does not lag).
- Minimum-jerk timing between via-points (the hand stops at each), sampled at
  `sample_period`; segment durations are whole numbers of samples so via-points are hit.
- Joints by damped least-squares IK (ArmKinematics.ik) sample by sample, seeded with the
  previous solution. A sample whose grip-point error exceeds 1 mm (or 1 mrad) is refused,
  and so is one outside the joint limits, faster than the velocity limits, or in contact
  with the scene (PandaSim.first_contact, fingers open; fingers on the cup do not count,
  the palm does). A segment with a colliding sample has its via-points raised and the demo
  is remade; a demo that still fails is drawn again.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..robot.kinematics import ArmKinematics
from ..robot.profile import GRASP_FRAME, RobotProfile, default_profile
from ..sim.scene import SceneConfig, SceneObject, load_scene, load_scene_for, resolve_profile
from ..sim.task_reach import CARRY_CLEARANCE, GRASP_DEPTH, RELEASE_DROP
from .demos import Demonstrations

log = logging.getLogger(__name__)

SOURCE = "scripted_cup_task"
GENERATOR_VERSION = 1  # bump when the script changes: it is part of the fingerprint

# Geometry of the script (m): why each value is what it is. The grasp depth, carry clearance
# and release drop are sim.task_reach's (the start-up check of the same poses).
PRE_GRASP_CLEARANCE = 0.10  # grip point above the rim before descending
RAISE_STEP = 0.01  # a segment with a colliding sample gets its via-points raised by this
MAX_RAISES = 5
MAX_DRAWS = 3
MAX_POSITION_ERROR = 1e-3  # m: refuse IK worse than this
MAX_ROTATION_ERROR = 1e-3  # rad


@dataclass(frozen=True)
class ViaPoint:
    """A grip-point pose the script passes through (and stops at), with its nominal move time.

    `tilt` is the rotation (rad) about the horizontal pour axis from the pointing-down
    orientation; `duration` is the nominal time of the move that ends here (s); `dwell` a
    pause after arriving (s); `offset` the size of its random position offset (m, per axis).
    """

    name: str
    position: tuple[float, float, float]
    tilt: float = 0.0
    duration: float = 0.0
    dwell: float = 0.0
    offset: float = 0.015
    bow: float = 0.0  # largest sideways bow of the move that ends here (m)


@dataclass(frozen=True)
class DemoReport:
    """What one generated demo looks like and how well IK tracked it."""

    index: int
    duration: float  # s
    samples: int
    worst_position_error: float  # m, grip point
    worst_rotation_error: float  # rad
    pour_angle: float  # rad
    max_speed_ratio: float  # largest |qdot| / velocity limit over the demo
    raised: float  # m the via-points had to be raised to clear the scene
    draws: int  # 1 unless a draw failed and was replaced

    def describe(self) -> str:
        return (
            f"demo {self.index}: {self.duration:.2f} s ({self.samples} samples), worst IK error "
            f"{self.worst_position_error * 1e3:.4f} mm / {self.worst_rotation_error * 1e3:.4f} mrad, "
            f"pour {np.degrees(self.pour_angle):.1f} deg, speed {self.max_speed_ratio:.2f} of the limit, "
            f"raised {self.raised * 100:.1f} cm, draws {self.draws}"
        )


class ScriptError(RuntimeError):
    """A draw of a demo that cannot be followed (IK error, limits, speed or a collision)."""

    def __init__(self, message: str, segment: int | None = None) -> None:
        super().__init__(message)
        self.segment = segment  # the via-point index whose move collided, when a collision


# --- the arm ------------------------------------------------------------------------------------
def __getattr__(name: str):
    """GRIP_FRAME: the frame the Panda's demos move (its profile's grasp frame), as before profiles."""
    if name == "GRIP_FRAME":
        return default_profile().grasp.frame
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _is_panda(profile: RobotProfile) -> bool:
    return profile == default_profile()


def grip_frame(profile: RobotProfile | str | None = None) -> str:
    """The frame the script moves: the Panda's grasp frame (as before profiles), else the
    profile's grasp point (GRASP_FRAME: the grasp frame moved by its offset)."""
    profile = resolve_profile(profile)
    return profile.grasp.frame if _is_panda(profile) else GRASP_FRAME


def grip_kinematics(profile: RobotProfile | str | None = None) -> ArmKinematics:
    profile = resolve_profile(profile)
    return profile.kinematics(grip_frame(profile))


def _home_of(profile: RobotProfile, home: np.ndarray | None) -> np.ndarray:
    """`home`, or the arm's own home for None."""
    if home is None:
        return profile.home_pose()
    return np.asarray(home, dtype=float)


def scene_for(profile: RobotProfile | str | None = None) -> SceneConfig:
    """The scene the demos of this arm are made in: config/scene.yaml placed for it."""
    profile = resolve_profile(profile)
    return load_scene() if _is_panda(profile) else load_scene_for(profile)


# --- geometry -----------------------------------------------------------------------------------
def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues: rotation by `angle` about the unit vector `axis`."""
    x, y, z = axis / np.linalg.norm(axis)
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)


def tilt_angle(rotation: np.ndarray) -> np.ndarray:
    """Angle(s) (rad) between the hand's approach axis (its z) and straight down."""
    z_axis = np.asarray(rotation)[..., :, 2]
    return np.arccos(np.clip(-z_axis[..., 2], -1.0, 1.0))


def pour_axis(scene: SceneConfig) -> np.ndarray:
    """The horizontal axis the hand turns about to pour: normal to the carry direction
    (cup to red container), so the cup tips forward, the way it was travelling."""
    cup, red = scene.object("cup"), scene.object("red_container")
    d = np.array(red.position[:2]) - np.array(cup.position[:2])
    d = d / np.linalg.norm(d)
    return np.array([-d[1], d[0], 0.0])


def cup_task_via_points(scene: SceneConfig | None = None, home: np.ndarray | None = None,
                        pour_angle: float = np.radians(75.0), *,
                        profile: RobotProfile | str | None = None) -> list[ViaPoint]:
    """The nominal via-points of the task in the scene (no random variation) for the arm of
    `profile` (default the Panda) from `home` (None: the arm's home).

    Heights: the grip point holds the cup GRASP_DEPTH below its rim, so the carried cup's
    bottom hangs `cup height - GRASP_DEPTH` below the grip point; it is carried
    CARRY_CLEARANCE above the taller container's rim.
    """
    profile = resolve_profile(profile)
    scene = scene or scene_for(profile)
    cup, red, green = (scene.object(n) for n in ("cup", "red_container", "green_bin"))
    home_p, _ = grip_kinematics(profile).forward(_home_of(profile, home))
    hang = cup.size[2] - GRASP_DEPTH  # grip point to the bottom of the held cup
    grasp_z = cup.top - GRASP_DEPTH
    carry_z = max(red.top, green.top, cup.top) + hang + CARRY_CLEARANCE
    # Release: the cup's bottom lowered towards the bin's rim, never below it.
    release_z = max(carry_z - RELEASE_DROP, green.top + hang + 0.01)
    cx, cy = cup.position[:2]
    return [
        ViaPoint("home", tuple(home_p), offset=0.0),
        ViaPoint("pre_grasp", (cx, cy, cup.top + PRE_GRASP_CLEARANCE), duration=2.0, offset=0.01, bow=0.02),
        ViaPoint("grasp", (cx, cy, grasp_z), duration=1.3, dwell=0.5, offset=0.005),
        ViaPoint("lift", (cx, cy, carry_z), duration=1.2, offset=0.01),
        ViaPoint("over_red", (*red.position[:2], carry_z), duration=2.2, bow=0.03),
        ViaPoint("pour", (*red.position[:2], carry_z), tilt=pour_angle, duration=2.0, dwell=0.6, offset=0.01),
        ViaPoint("untilt", (*red.position[:2], carry_z), duration=1.6, offset=0.01),
        ViaPoint("over_green", (*green.position[:2], carry_z), duration=2.0, bow=0.03),
        ViaPoint("release", (*green.position[:2], release_z), duration=1.0, dwell=0.4, offset=0.01),
    ]


# --- one demo ------------------------------------------------------------------------------------
def _min_jerk(s: np.ndarray) -> np.ndarray:
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def _lowpass_noise(rng: np.random.Generator, n: int, period: float, cutoff_hz: float,
                   rms: float) -> np.ndarray:
    """(n, 3) smooth noise: white noise through a first-order filter run forward and backward
    (zero phase, like a 2nd-order low-pass), scaled to `rms` per axis."""
    if rms <= 0.0 or n < 2:
        return np.zeros((n, 3))
    alpha = 1.0 - np.exp(-2.0 * np.pi * cutoff_hz * period)
    pad = int(3.0 / (cutoff_hz * period)) + 1  # burn-in so the ends are not tied to zero
    x = rng.standard_normal((n + 2 * pad, 3))
    for direction in (1, -1):
        x = x[::direction]
        y = np.empty_like(x)
        y[0] = x[0]
        for t in range(1, len(x)):
            y[t] = y[t - 1] + alpha * (x[t] - y[t - 1])
        x = y[::direction]
    x = x[pad:pad + n]
    x -= x.mean(axis=0)
    return x * (rms / max(float(np.sqrt(np.mean(x**2))), 1e-12))


def _drawn_variation(rng: np.random.Generator, nominal: list[ViaPoint], duration_jitter: float,
                     pour_range: tuple[float, float],
                     offset_scale: float = 1.0) -> tuple[list[ViaPoint], float]:
    """The nominal via-points with this draw's offsets, durations, bows and pour angle."""
    pour = float(rng.uniform(*pour_range))
    drawn = []
    for vp in nominal:
        size = vp.offset * offset_scale  # x 1.0 is exact: the Panda's draws are unchanged
        offset = rng.uniform(-size, size, size=3)
        scale = rng.uniform(1.0 - duration_jitter, 1.0 + duration_jitter, size=2)
        drawn.append(dataclasses.replace(
            vp,
            position=tuple(np.asarray(vp.position) + offset),
            tilt=pour if vp.tilt else 0.0,
            duration=vp.duration * scale[0],
            dwell=vp.dwell * scale[1],
            bow=vp.bow * float(rng.uniform(-1.0, 1.0)),
        ))
    # Pour, untilt and the arrival over the container happen at one spot: one offset for them.
    for i in range(1, len(drawn)):
        if drawn[i].name in ("pour", "untilt"):
            drawn[i] = dataclasses.replace(drawn[i], position=drawn[i - 1].position)
    return drawn, pour


def _cartesian_path(via: list[ViaPoint], axis: np.ndarray, home_rotation: np.ndarray, period: float,
                    raised: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Grip-point positions (T, 3), rotations (T, 3, 3) and the segment index of each sample.

    Each move is minimum-jerk in time along a straight line plus a sideways bow
    (sin(pi s) shaped, horizontal, perpendicular to the move); the rotation turns about
    the pour axis with the same timing. Dwells hold the pose.
    """
    positions = [np.asarray(via[0].position, dtype=float)[None]]
    rotations = [home_rotation[None]]
    segment = [np.zeros(1, dtype=int)]
    for i in range(1, len(via)):
        p0 = np.asarray(via[i - 1].position) + [0.0, 0.0, raised[i - 1]]
        p1 = np.asarray(via[i].position) + [0.0, 0.0, raised[i]]
        n = max(int(round(via[i].duration / period)), 2)
        s = _min_jerk(np.arange(1, n + 1) / n)
        move = p1 - p0
        side = np.array([-move[1], move[0], 0.0])
        norm = np.linalg.norm(side)
        bow = (via[i].bow / norm) * side if norm > 1e-6 else np.zeros(3)
        positions.append(p0 + s[:, None] * move + np.sin(np.pi * s)[:, None] * bow)
        tilt = via[i - 1].tilt + s * (via[i].tilt - via[i - 1].tilt)
        rotations.append(np.stack([_rotation(axis, a) @ home_rotation for a in tilt]))
        segment.append(np.full(n, i))
        k = int(round(via[i].dwell / period))
        if k:
            positions.append(np.repeat(positions[-1][-1:], k, axis=0))
            rotations.append(np.repeat(rotations[-1][-1:], k, axis=0))
            segment.append(np.full(k, i))
    return np.concatenate(positions), np.concatenate(rotations), np.concatenate(segment)


def _follow(kin: ArmKinematics, sim, positions: np.ndarray, rotations: np.ndarray, segment: np.ndarray,
            home: np.ndarray, period: float) -> tuple[np.ndarray, float, float, float]:
    """Joints (T, n) by IK seeded with the previous sample, each sample checked.

    Returns the joints, the worst position and rotation errors and the largest
    |qdot| / velocity limit. Raises ScriptError on the first bad sample.
    """
    lim = kin.limits
    joints = np.empty((len(positions), kin.n_joints))
    q = np.asarray(home, dtype=float)
    worst_p = worst_r = 0.0
    for t in range(len(positions)):
        q, _ = kin.ik(positions[t], rotations[t], q, home)
        err = kin.pose_error(q, positions[t], rotations[t])
        e_p, e_r = float(np.linalg.norm(err[:3])), float(np.linalg.norm(err[3:]))
        if e_p > MAX_POSITION_ERROR or e_r > MAX_ROTATION_ERROR:
            raise ScriptError(f"IK error {e_p * 1e3:.2f} mm / {e_r * 1e3:.2f} mrad at sample {t}")
        if np.any(q < lim.lower) or np.any(q > lim.upper):
            raise ScriptError(f"sample {t} is outside the joint limits: {q.round(4).tolist()}")
        contact = sim.first_contact(q)
        if contact is not None:
            raise ScriptError(f"sample {t} collides: {contact.describe()}", segment=int(segment[t]))
        worst_p, worst_r = max(worst_p, e_p), max(worst_r, e_r)
        joints[t] = q
    speed = np.abs(np.diff(joints, axis=0)) / period / lim.velocity
    ratio = float(speed.max()) if len(speed) else 0.0
    if ratio > 1.0:
        raise ScriptError(f"joint speed {ratio:.2f} times the velocity limit")
    return joints, worst_p, worst_r, ratio


def _one_demo(rng: np.random.Generator, index: int, nominal: list[ViaPoint], kin: ArmKinematics, sim,
              axis: np.ndarray, home: np.ndarray, period: float,
              settings: dict) -> tuple[np.ndarray, DemoReport]:
    home_rotation = kin.forward(home)[1]
    failure = None
    for draw in range(1, MAX_DRAWS + 1):
        via, pour = _drawn_variation(rng, nominal, settings["duration_jitter"], settings["pour_range"],
                                     settings["offset_scale"])
        tremor_seed = rng.integers(2**63)
        raised = np.zeros(len(via))
        for _ in range(MAX_RAISES + 1):
            positions, rotations, segment = _cartesian_path(via, axis, home_rotation, period, raised)
            noise = _lowpass_noise(np.random.default_rng(tremor_seed), len(positions), period,
                                   settings["tremor_cutoff"], settings["tremor_rms"])
            ramp = np.clip(np.arange(len(positions)) * period / 0.3, 0.0, 1.0)  # start exactly at home
            positions = positions + ramp[:, None] * noise
            try:
                joints, e_p, e_r, ratio = _follow(kin, sim, positions, rotations, segment, home, period)
            except ScriptError as exc:
                failure = exc
                if exc.segment is None:
                    break  # not a collision: raising does not help, draw again
                raised[max(exc.segment - 1, 1):exc.segment + 1] += RAISE_STEP  # never the home pose
                log.info("demo %d: %s; raising via-points around %s", index, exc, via[exc.segment].name)
                continue
            report = DemoReport(index, (len(joints) - 1) * period, len(joints), e_p, e_r, pour, ratio,
                                float(raised.max()), draw)
            return joints, report
        log.warning("demo %d, draw %d failed: %s", index, draw, failure)
    raise RuntimeError(f"scripted demo {index}: no draw of {MAX_DRAWS} could be followed; last: {failure}")


# --- public API ------------------------------------------------------------------------------------
def make_cup_demos(
    n_demos: int = 20,
    seed: int = 0,
    sample_period: float = 0.01,
    scene: SceneConfig | None = None,
    *,
    home: np.ndarray | None = None,
    duration_jitter: float = 0.2,
    pour_range_deg: tuple[float, float] = (65.0, 85.0),
    tremor_rms: float = 0.001,
    tremor_cutoff: float = 2.0,
    offset_scale: float = 1.0,
    profile: RobotProfile | str | None = None,
) -> tuple[Demonstrations, list[DemoReport]]:
    """`n_demos` scripted demos of the cup task and a report per demo (see the module docstring).

    Deterministic for given arguments. `profile`: the arm (a RobotProfile, a bundled robot's
    name or a profile file; default the Panda); `scene` None: scene_for(profile); `home` None:
    the arm's home (the profile's). The joint trajectories are in the profile's
    arm-joint order, start at `home` and are sampled every `sample_period` s.
    `offset_scale` scales the via-points' random offsets (0: the nominal via-points, exactly).
    """
    from ..sim.panda_sim import PandaSim  # MuJoCo: only needed here

    if int(n_demos) < 1:
        raise ValueError(f"n_demos must be at least 1, got {n_demos}")
    if not (np.isfinite(sample_period) and 0.0 < sample_period <= 0.1):
        raise ValueError(f"sample_period must be in (0, 0.1] s, got {sample_period}")
    if not 0.0 <= duration_jitter < 1.0:
        raise ValueError(f"duration_jitter must be in [0, 1), got {duration_jitter}")
    lo, hi = pour_range_deg
    if not 0.0 < lo <= hi < 120.0:
        raise ValueError(f"pour_range_deg must be an increasing pair in (0, 120), got {pour_range_deg}")
    if not (np.isfinite(offset_scale) and offset_scale >= 0.0):
        raise ValueError(f"offset_scale must be a finite value >= 0, got {offset_scale}")
    profile = resolve_profile(profile)
    panda = _is_panda(profile)
    scene = scene or scene_for(profile)
    home = _home_of(profile, home)
    # Checks the home pose: within limits, collision-free. The Panda's sim exactly as before.
    sim = PandaSim(scene, home=home) if panda else PandaSim(scene, home=home, profile=profile)
    kin = grip_kinematics(profile)
    nominal = cup_task_via_points(scene, home, profile=profile)
    axis = pour_axis(scene)
    settings = dict(duration_jitter=float(duration_jitter), pour_range=(np.radians(lo), np.radians(hi)),
                    tremor_rms=float(tremor_rms), tremor_cutoff=float(tremor_cutoff),
                    offset_scale=float(offset_scale))
    rng = np.random.default_rng(seed)
    trajectories, reports = [], []
    for i in range(int(n_demos)):
        joints, report = _one_demo(rng, i, nominal, kin, sim, axis, home, float(sample_period), settings)
        log.info(report.describe())
        trajectories.append(joints)
        reports.append(report)
    fingerprint_settings = {
        "generator": f"{SOURCE} v{GENERATOR_VERSION}", "n_demos": int(n_demos), "seed": int(seed),
        "home": home, "duration_jitter": duration_jitter, "pour_range_deg": list(pour_range_deg),
        "tremor_rms": tremor_rms, "tremor_cutoff": tremor_cutoff, "scene": dataclasses.asdict(scene),
    }
    # Only what differs from the Panda's defaults joins the fingerprint: the Panda's stays as it was.
    if offset_scale != 1.0:
        fingerprint_settings["offset_scale"] = float(offset_scale)
    if not panda:
        fingerprint_settings["robot"] = {"name": profile.name, "chain_hash": profile.chain_hash()}
    demos = Demonstrations.from_arrays(trajectories, sample_period, joint_names=profile.arm_joints,
                                       source=SOURCE, settings=fingerprint_settings)
    return demos, reports


def scripted_cup_demos(
    n_demos: int = 20, seed: int = 0, sample_period: float = 0.01, scene: SceneConfig | None = None, **kwargs
) -> Demonstrations:
    """The demos of make_cup_demos without the reports (which go to the log at INFO)."""
    return make_cup_demos(n_demos, seed, sample_period, scene, **kwargs)[0]


def hand_paths(demos: Demonstrations | Sequence[np.ndarray], frame: str | None = None, *,
               profile: RobotProfile | str | None = None) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per demo, the frame's positions (T, 3) and tilt from pointing down (T,) by FK (frame
    None: the arm's grip frame)."""
    trajectories = demos.trajectories if isinstance(demos, Demonstrations) else demos
    profile = resolve_profile(profile)
    kin = profile.kinematics(frame or grip_frame(profile))
    out = []
    for traj in trajectories:
        poses = [kin.forward(q) for q in np.asarray(traj)]
        out.append((np.array([p for p, _ in poses]), tilt_angle(np.array([r for _, r in poses]))))
    return out


# --- plotting ------------------------------------------------------------------------------------
def _footprint(obj: SceneObject, view: str):
    """The object's outline in the top (x, y) or side (y, z) view, as a matplotlib patch."""
    from matplotlib.patches import Circle, Rectangle

    x, y, z = obj.position
    sx, sy, sz = obj.size
    light = sum(obj.rgba[:3]) > 2.4  # a white cup would vanish on the white background
    edge = "dimgray" if light else obj.rgba[:3]
    style = dict(facecolor=(*obj.rgba[:3], 0.35), edgecolor=edge, linewidth=1.5)
    if view == "top":
        if obj.shape == "cylinder":
            return Circle((x, y), sx / 2, **style)
        return Rectangle((x - sx / 2, y - sy / 2), sx, sy, **style)
    return Rectangle((y - sy / 2, z - sz / 2), sy, sz, **style)


def plot_demos(demos: Demonstrations | Sequence[np.ndarray], path: str | Path,
               scene: SceneConfig | None = None, frame: str | None = None, title: str | None = None, *,
               profile: RobotProfile | str | None = None) -> Path:
    """Draw the demos' grip-point paths over the scene to a PNG: top view (x, y) and side
    view from the front (y, z), objects as their outlines, pouring samples (tilt > 45°) in
    bold, the base at the origin. Returns the path written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    profile = resolve_profile(profile)
    scene = scene or scene_for(profile)
    grip = grip_frame(profile)
    frame = frame or grip
    paths = hand_paths(demos, frame, profile=profile)
    fig, (top, side) = plt.subplots(1, 2, figsize=(13, 6))
    for obj in scene.objects:
        top.add_patch(_footprint(obj, "top"))
        side.add_patch(_footprint(obj, "side"))
        # Below the outline; objects standing on others (the cup) above it, so labels do not overlap.
        above = obj.stands_on is not None
        label_xy = (obj.position[0], obj.position[1] + (1 if above else -1) * (obj.size[1] / 2 + 0.01))
        top.annotate(obj.name, label_xy, ha="center", va="bottom" if above else "top", fontsize=8)
    nominal = None
    if frame == grip:
        nominal = np.array([vp.position for vp in cup_task_via_points(scene, profile=profile)])
    if nominal is not None:
        top.plot(nominal[:, 0], nominal[:, 1], "kx", markersize=7, label="nominal via-points")
        side.plot(nominal[:, 1], nominal[:, 2], "kx", markersize=7)
    colors = plt.cm.viridis(np.linspace(0.0, 0.9, max(len(paths), 1)))
    for (p, tilt), color in zip(paths, colors, strict=True):
        pouring = tilt > np.radians(45.0)
        top.plot(p[:, 0], p[:, 1], color=color, linewidth=0.8)
        side.plot(p[:, 1], p[:, 2], color=color, linewidth=0.8)
        top.plot(p[pouring, 0], p[pouring, 1], ".", color="red", markersize=3)
        side.plot(p[pouring, 1], p[pouring, 2], ".", color="red", markersize=3)
        top.plot(*p[0, :2], "ko", markersize=4)
    top.plot(0, 0, "ks", markersize=10, label="robot base")
    top.plot([], [], ".", color="red", label="tilt > 45° (pouring)")
    top.set(xlabel="x (m, forward)", ylabel="y (m, left)", title="top view", aspect="equal",
            xlim=(-0.1, 0.8), ylim=(-0.45, 0.7))
    side.axhline(0.0, color="saddlebrown", linewidth=2)
    side.set(xlabel="y (m, left)", ylabel="z (m, above the table)", title="side view (from the front)",
             aspect="equal", xlim=(-0.45, 0.7), ylim=(-0.02, 0.65))
    top.legend(loc="lower left", fontsize=8)
    for ax in (top, side):
        ax.grid(alpha=0.3)
    frame_name = f"grip point ({frame})" if frame == grip else frame
    fig.suptitle(title or f"{len(paths)} scripted cup-task demos: {frame_name} paths")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


__all__ = [
    "SOURCE", "DemoReport", "ViaPoint", "cup_task_via_points", "grip_frame", "grip_kinematics",
    "hand_paths", "scene_for",
    "make_cup_demos", "plot_demos", "pour_axis", "scripted_cup_demos", "tilt_angle",
]
