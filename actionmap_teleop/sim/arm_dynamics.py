"""The Panda arm's rigid-body dynamics under joint velocity servos: what `PandaSim(dynamics=True)` moves by.

`PandaSim` is kinematic: it integrates whatever velocity it is given, so a command is
executed at once and exactly. `ArmDynamics` says instead what a real arm under joint
velocity control does with the command over one control tick: a separate, small MuJoCo
model of the arm alone, compiled from the same URDF as the scene (example-robot-data's
panda.urdf, through `scene.panda_mjcf_urdf`), stepped at DT_PHYSICS = 1 ms, n =
round(tick / 1 ms) substeps per tick (10 at the sim's 100 Hz).

The model:
- inertias: the URDF's `<inertial>` of every link (mass, centre of mass, full inertia
  tensor); its collision and visual geoms are stripped (no meshes to load, no contacts: the
  scene's collision checks stay PandaSim's); contacts and joint-limit constraints are
  disabled (PandaSim clamps the positions, as in kinematic mode). The fingers are welded to
  the hand (their joints and the URDF's mimic equality removed; PandaSim moves them
  kinematically, 15 g each); the held cup's 0.2 kg is not added. The URDF's joint damping
  (0.003 N m s/rad) is kept.
- the drives' rotor inertia, which a URDF does not carry: ARMATURE = 0.1 kg m^2 on each arm
  joint, MuJoCo Menagerie's value for its Panda. Without it the arm has modes of almost no
  inertia (joints 1 and 3 turning against each other when joint 2 is near 0: ~0.02 kg m^2),
  and an effort-saturated servo on them overshoots every 1 ms physics step: in a trial of
  the greedy SCN user, joints 1 and 3 were seen chattering at +-2 rad/s with the command at
  0.1 rad/s.
- gravity compensated: every body has MuJoCo's `gravcomp` = 1 (an anti-gravity force at its
  centre of mass that cancels gravity exactly), routed through the actuators
  (`actuatorgravcomp` on each arm joint): like the Panda's own controller, which adds the
  gravity torque to what it is asked for, so the sum (servo + gravity) is what the joint's
  effort limit bounds.
- a velocity servo per arm joint: MuJoCo `<velocity>` actuators, force = kv (ctrl - qdot),
  the actuator's force limited to the URDF's `<limit effort=...>` (87 N m joints 1-4, 12 N m
  joints 5-7: `forcerange`; the joint's `actuatorfrcrange` bounds servo + gravity), ctrl to
  the URDF's velocity limits (`ctrlrange`). Integrated with `implicitfast` (the servos'
  velocity feedback implicitly: stable at these gains).
- the achieved velocity is kept within the URDF's velocity limits after every substep (the
  Panda's own velocity limiter; a coupled joint can otherwise overshoot its command briefly).

Gains, KV (N m s/rad): kv_j = sum_k |M_jk(home)| / TAU_NOMINAL, the row sums of the
joint-space inertia matrix (armature included) at the ready pose over TAU_NOMINAL = 8 ms,
rounded:

    joint           1      2      3      4      5      6      7
    kv            150    305    205    240     35     41     15
    row sum of M  1.20   2.45   1.66   1.92   0.283  0.330  0.122   (kg m^2, at home)
    M_jj          0.630  1.654  1.084  1.056  0.143  0.154  0.107

Row sums rather than the diagonal because the joints are coupled (M is far from diagonal):
since v'Mv <= sum_j (sum_k |M_jk|) v_j^2, every mode of the servoed arm has a time constant
of at most TAU_NOMINAL at the ready pose (measured there: 1.9 to 8.0 ms). Over the whole joint
space (3000 random poses) the modes lie between 0.61 ms (above half a physics step: a
saturated servo does not chatter at 1 kHz) and 29 ms. Gains from the diagonal (M_jj / 10 ms)
left coupled modes of 17-55 ms: the greedy SCN user (lockstep, seeds 0 and 1) then got stuck
at the pour and took 10 and 17 s longer over the task.

Measured from rest at the home pose (test/test_sim_dynamics.py checks these bounds): a step of
0.2 rad/s on one joint reaches 63 % in 4-8 ms (time constant, joint 1..7: 4, 6, 6, 5, 5, 5,
8 ms) and stays within 5 % (every joint, the others' coupled motion included) from 14-23 ms
on; a step of 1 rad/s saturates each servo (87 or 12 N m) and is within 5 % in 18-25 ms;
random steps of up to 0.3 rad/s on all joints at once, at poses of the cup task, within 5 %
in 39 ms (median; 90 % within 65 ms, all within 77 ms). A P servo has no integral term: a
velocity-dependent load (Coriolis, centrifugal) leaves a steady error of load / kv: up to
~0.2 rad/s with every joint near its velocity limit.

Any other profiled arm (`ArmDynamics(profile=...)`, `PandaSim(profile=..., dynamics=True)`):
the same model from its URDF (every joint but the arm joints welded, every equality
removed), the same ARMATURE, its URDF's effort and velocity limits, and gains chosen by the
Panda's rule, kv_j = row sums of M(home) / TAU_NOMINAL (`default_kv`), at the profile's home.
The URDF's joint damping and friction are dropped (the drive compensates them, as it does
gravity): the xArm 7's (2-10 N m s/rad, 1 N m on every joint) left a P servo of these gains a
steady error of (damping v + friction) / kv, 0.08 rad/s at a 0.1 rad/s command. Not measured
beyond test/test_sim_any_arm.py's check that a command is followed (UR5, xArm 7).
"""

from __future__ import annotations

import copy
import re
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import mujoco
import numpy as np

from actionmap_teleop.robot.profile import RobotProfile
from actionmap_teleop.sim.scene import panda_mjcf_urdf, resolve_profile, sim_robot

DT_PHYSICS = 0.001  # s: the physics step, 1 kHz
TAU_NOMINAL = 0.008  # s: the slowest servo time constant at home (the ready pose) the gains are chosen for
ARMATURE = 0.1  # kg m^2 per arm joint: the drives' rotor inertia (MuJoCo Menagerie's Panda), not in the URDF
# kv_j = sum_k |M_jk(home)| / TAU_NOMINAL, rounded (module docstring), N m s/rad
KV: tuple[float, ...] = (150.0, 305.0, 205.0, 240.0, 35.0, 41.0, 15.0)


def substeps(tick: float) -> int:
    """How many physics steps one control tick of `tick` s is: round(tick / DT_PHYSICS), at least 1."""
    if not (np.isfinite(tick) and tick > 0):
        raise ValueError(f"tick must be positive and finite, got {tick}")
    return max(1, round(tick / DT_PHYSICS))


def _is_panda(profile: RobotProfile | None) -> bool:
    return profile is None or sim_robot(profile).is_panda


def arm_spec(kv=KV, urdf: Path | None = None, armature: float = ARMATURE,
             profile: RobotProfile | str | None = None) -> mujoco.MjSpec:
    """The uncompiled arm-only model (module docstring): URDF inertias, no geoms or contacts,
    gravity compensated, a velocity servo on each arm joint (the profile's; default the Panda's)."""
    profile = resolve_profile(profile)
    joints = profile.arm_joints
    kv = np.asarray(kv, dtype=float).reshape(-1)
    if kv.shape != (len(joints),) or not np.all(np.isfinite(kv) & (kv > 0)):
        raise ValueError(f"kv must be {len(joints)} positive gains, got {kv.tolist()}")
    urdf_text = panda_mjcf_urdf(urdf) if _is_panda(profile) else profile.mjcf_urdf()
    text = re.sub(r"<collision>.*?</collision>", "", urdf_text, flags=re.DOTALL)
    spec = mujoco.MjSpec.from_string(text)
    spec.modelname = "actionmap_teleop_arm_dynamics"
    for equality in list(spec.equalities):  # the fingers' mimic joint
        spec.delete(equality)
    panda = _is_panda(profile)
    others = profile.gripper.joints if panda else [j.name for j in spec.joints if j.name not in joints]
    for name in others:  # welded: the sim moves the fingers kinematically
        spec.delete(spec.joint(name))
    for body in spec.bodies:
        body.gravcomp = 1.0
    spec.option.timestep = DT_PHYSICS
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_LIMIT
    velocity = profile.joint_limits().velocity
    for i, name in enumerate(joints):
        joint = spec.joint(name)
        if not _is_panda(profile):  # compensated by the drive, as gravity is (module docstring)
            joint.damping, joint.frictionloss = [0.0, 0.0, 0.0], 0.0
        joint.actgravcomp = True
        joint.armature = armature
        effort = float(joint.actfrcrange[1])  # MuJoCo's URDF import: <limit effort=...>
        if not effort > 0:
            raise ValueError(f"{name} has no effort limit in the URDF")
        joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_TRUE
        actuator = spec.add_actuator(name=f"{name}_velocity", target=name,
                                     trntype=mujoco.mjtTrn.mjTRN_JOINT)
        actuator.set_to_velocity(kv=float(kv[i]))
        actuator.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        actuator.forcerange = [-effort, effort]
        actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        actuator.ctrlrange = [-velocity[i], velocity[i]]
    return spec


@lru_cache(maxsize=4)
def _compiled(kv: tuple[float, ...]) -> mujoco.MjModel:
    return arm_spec(kv).compile()


@lru_cache(maxsize=8)
def _compiled_arm(kv: tuple[float, ...], profile: RobotProfile) -> mujoco.MjModel:
    return arm_spec(kv, profile=profile).compile()


def arm_model(kv=KV, profile: RobotProfile | str | None = None) -> mujoco.MjModel:
    """The compiled arm-only model, cached per gains and arm; shared: do not modify it."""
    gains = tuple(float(k) for k in kv)
    return _compiled(gains) if _is_panda(profile) else _compiled_arm(gains, resolve_profile(profile))


@lru_cache(maxsize=8)
def _default_kv(profile: RobotProfile) -> tuple[float, ...]:
    model = arm_spec(np.ones(profile.n_joints), profile=profile).compile()
    data = mujoco.MjData(model)
    data.qpos[:] = profile.home_pose()
    mujoco.mj_forward(model, data)
    mass = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, mass)
    return tuple(float(k) for k in np.abs(mass).sum(axis=1) / TAU_NOMINAL)


def default_kv(profile: RobotProfile | str | None = None) -> tuple[float, ...]:
    """The servo gains of an arm: KV for the Panda; for another, the same rule (module docstring:
    kv_j = sum_k |M_jk(home)| / TAU_NOMINAL), unrounded."""
    return KV if _is_panda(profile) else _default_kv(resolve_profile(profile))


@dataclass(frozen=True)
class TickResult:
    """One control tick of the dynamics, from (q, qdot) under a constant velocity command.

    `velocity[k]` and `force[k]` are the joint velocities (rad/s) and the servos' forces
    (N m) of substep k (every substep with `record`, else the last one only); `q` and `qdot`
    the state at the end of the tick; `displacement` = q - q at the start (rad).
    """

    q: np.ndarray
    qdot: np.ndarray
    displacement: np.ndarray
    velocity: np.ndarray  # (N, 7), or (1, 7) without record
    force: np.ndarray  # (N, 7): actuator forces, within forcerange
    joint_force: np.ndarray  # (N, 7): servo + gravity compensation at each joint, within the effort
    command: np.ndarray  # (7,): the command as the servos took it (within ctrlrange)

    @property
    def tracking_error(self) -> float:
        """The largest |command - achieved velocity| over the joints at the end of the tick (rad/s)."""
        return float(np.max(np.abs(self.command - self.qdot)))


class ArmDynamics:
    """The arm alone under velocity servos, stepped one control tick at a time.

    Stateless between calls: each `tick` starts from the (q, qdot) it is given (PandaSim keeps
    the state, so its position limits, refused collisions and resets are the truth). A tick of
    dt s is n = substeps(dt) physics steps of dt / n (1 ms when dt is a whole number of ms).
    """

    def __init__(self, kv=None, profile: RobotProfile | str | None = None) -> None:
        profile = resolve_profile(profile)
        kv = default_kv(profile) if kv is None else kv
        self.model = copy.copy(arm_model(kv, profile))  # its own: tick() sets the timestep
        self.data = mujoco.MjData(self.model)
        m = self.model
        joints = profile.arm_joints
        names = tuple(m.joint(i).name for i in range(m.njnt))
        if names != joints or m.nv != len(joints) or m.nu != len(joints):  # qpos: the arm joints
            raise RuntimeError(f"arm model has joints {names} and {m.nu} actuators, expected {joints}")
        self.kv = np.array(m.actuator_gainprm[:, 0])
        self.forcerange = np.array(m.actuator_forcerange)
        self.effort = np.array(m.jnt_actfrcrange[:, 1])
        self.ctrlrange = np.array(m.actuator_ctrlrange)
        limits = profile.joint_limits()
        self.velocity_limit = limits.velocity.copy()
        self._ctrl_lo, self._ctrl_hi = self.ctrlrange[:, 0].copy(), self.ctrlrange[:, 1].copy()
        self._vel_lo, self._vel_hi = -self.velocity_limit, self.velocity_limit.copy()

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """The joint-space inertia matrix (7, 7) at q (kg m^2)."""
        d = self.data
        d.qpos[:] = q
        mujoco.mj_forward(self.model, d)
        out = np.zeros((self.model.nv, self.model.nv))
        mujoco.mj_fullM(self.model, d, out)
        return out

    def tick(self, q: np.ndarray, qdot: np.ndarray, command: np.ndarray, dt: float,
             record: bool = False) -> TickResult:
        """One control tick of dt s from joint positions q and velocities qdot, the servos
        tracking `command` (rad/s, clipped to ctrlrange: the velocity limits) all along.
        `record`: keep every substep's velocities and forces (else only the last substep's)."""
        n = substeps(dt)
        m, d = self.model, self.data
        m.opt.timestep = dt / n
        q0 = np.asarray(q, dtype=float).reshape(-1)
        command = np.clip(np.asarray(command, dtype=float).reshape(-1), self._ctrl_lo, self._ctrl_hi)
        lo, hi = self._vel_lo, self._vel_hi
        mujoco.mj_resetData(m, d)
        d.qpos[:] = q0
        d.qvel[:] = np.clip(np.asarray(qdot, dtype=float).reshape(-1), lo, hi)
        d.ctrl[:] = command
        rows = n if record else 1
        velocity, force, joint_force = np.zeros((rows, m.nv)), np.zeros((rows, m.nu)), np.zeros((rows, m.nv))
        qvel, step, clip = d.qvel, mujoco.mj_step, np.clip
        for k in range(n):
            step(m, d)
            clip(qvel, lo, hi, out=qvel)  # the Panda's velocity limiter
            if record:
                velocity[k], force[k], joint_force[k] = qvel, d.actuator_force, d.qfrc_actuator
        if not record:
            velocity[0], force[0], joint_force[0] = qvel, d.actuator_force, d.qfrc_actuator
        q_end = d.qpos.copy()
        return TickResult(q=q_end, qdot=qvel.copy(), displacement=q_end - q0, velocity=velocity,
                          force=force, joint_force=joint_force, command=command)
