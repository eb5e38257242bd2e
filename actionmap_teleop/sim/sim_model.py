"""The MuJoCo model of an arm in its scene, and where each part sits in it (for sim/panda_sim.py).

`SimModel` builds the model (scene.build_model, shared and cached: not to be modified) and its
data, looks up the joints' qpos addresses and the bodies the contact rules and the grasp
name, and sets and reads a configuration: the arm's and the fingers' joints, the cups' free
bodies and their content spheres (mocap bodies: drawn only). It holds no arm state: PandaSim
does, and puts it here before each kinematics or collision query.
"""

from __future__ import annotations

import mujoco
import numpy as np

from actionmap_teleop.robot.profile import RobotProfile
from actionmap_teleop.sim.contacts import Contact, ContactRules, collisions
from actionmap_teleop.sim.cup import Cup
from actionmap_teleop.sim.scene import SceneConfig, SimRobot, build_model


class SimModel:
    """The model, its data, and the arm's and the cups' places in them."""

    def __init__(self, scene: SceneConfig, profile: RobotProfile, robot: SimRobot,
                 cups: dict[str, Cup]) -> None:
        self.model = m = build_model(scene, profile)
        self.data = mujoco.MjData(m)
        self.cups = cups
        self.arm_qpos = np.array([m.joint(n).qposadr[0] for n in robot.arm_joints])
        self.finger_qpos = np.array([m.joint(n).qposadr[0] for n in robot.finger_joints])
        self.hand = m.body(robot.hand_body).id
        self.grip = m.body(robot.grip_body).id
        self.closing = m.body(robot.closing_body).id  # its y: the fingers' closing direction
        self.rules = ContactRules(
            hand=self.hand, fingers=frozenset(m.body(n).id for n in robot.finger_bodies),
            graspable=frozenset(m.body(o.name).id for o in scene.objects if o.graspable),
            robot=frozenset(m.body(n).id for n in robot.robot_bodies))
        self.cup_qpos = {n: int(m.joint(f"{n}_free").qposadr[0]) for n in cups}
        self.cup_body = {n: m.body(n).id for n in cups}
        self.mocap = {n: np.array([m.body(f"{n}_content{i}").mocapid[0] for i in range(c.count)], dtype=int)
                      for n, c in cups.items()}

    # --- configuration ---------------------------------------------------------------------------
    def set(self, q: np.ndarray, f: np.ndarray) -> None:
        """The arm's and the fingers' joints at (q, f), the cups where they are (no kinematics)."""
        self.data.qpos[self.arm_qpos] = q
        self.data.qpos[self.finger_qpos] = f
        for name, cup in self.cups.items():
            self.set_cup(name, cup.position, cup.rotation)

    def pose(self, q: np.ndarray, f: np.ndarray) -> None:
        """set(q, f), then forward kinematics."""
        self.set(q, f)
        mujoco.mj_kinematics(self.model, self.data)

    def set_cup(self, name: str, position: np.ndarray, rotation: np.ndarray) -> None:
        a = self.cup_qpos[name]
        self.data.qpos[a:a + 3] = position
        mujoco.mju_mat2Quat(self.data.qpos[a + 3:a + 7], np.ascontiguousarray(rotation).reshape(9))

    def sync_contents(self) -> None:
        """Place the content spheres where the cups' model has them."""
        for name, cup in self.cups.items():
            if cup.count:
                self.data.mocap_pos[self.mocap[name]] = cup.particle_positions()

    # --- poses at the configuration in data (after kinematics) -----------------------------------
    def hand_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Position (3,) and quaternion (w, x, y, z) of the hand frame."""
        return self.data.xpos[self.hand].copy(), self.data.xquat[self.hand].copy()

    def hand_frame(self) -> tuple[np.ndarray, np.ndarray]:
        """The hand's position and rotation matrix."""
        return self.data.xpos[self.hand].copy(), self.data.xmat[self.hand].reshape(3, 3).copy()

    def grip_frame(self) -> tuple[np.ndarray, np.ndarray]:
        """Grip point and the rotation whose y the fingers close along (the Panda's: its hand's)."""
        return self.data.xpos[self.grip].copy(), self.data.xmat[self.closing].reshape(3, 3).copy()

    # --- contacts --------------------------------------------------------------------------------
    def detect(self, q: np.ndarray, f: np.ndarray, held: Cup | None, first: bool = True,
               include_ignored: bool = False) -> list[Contact]:
        """Contacts at (q, f) with `held` in the hand; leaves data at that configuration."""
        self.pose(q, f)
        self._place_held(held)
        held_body = self.cup_body[held.name] if held is not None else None
        return collisions(self.model, self.data, self.rules, held_body, first=first,
                          include_ignored=include_ignored)

    def _place_held(self, held: Cup | None) -> None:
        """Move the held cup (in data only) to where the hand at data's configuration holds it."""
        if held is not None:
            hand_p = self.data.xpos[self.hand]
            hand_r = self.data.xmat[self.hand].reshape(3, 3)
            self.set_cup(held.name, *held.pose_in_hand(hand_p, hand_r))
            mujoco.mj_kinematics(self.model, self.data)
