"""The cup in PandaSim (sim/cup.py): a weld grasp only around the cup, a held cup cannot be pushed into
the scene, a released cup falls and lands upright, the contents pour by tilt, a reset restores all."""

import math

import numpy as np
import pytest

from actionmap_teleop.robot.panda import READY_POSE, PandaKinematics
from actionmap_teleop.sim.cup import held_volume, quat_to_mat
from actionmap_teleop.sim.panda_sim import FINGER_CLOSED, PandaSim

DT = 0.01


@pytest.fixture(scope="module")
def kin():
    return PandaKinematics()


@pytest.fixture(scope="module")
def q_grasp(kin):
    """The hand pointing down, the grip point 2 cm below the cup's rim, on its axis."""
    cup = PandaSim().scene.object("cup")
    _, down = kin.forward(READY_POSE)
    q, err = kin.ik(np.array(cup.position) + [0, 0, 0.1034 + 0.03], down, READY_POSE)
    assert err < 1e-5
    return q


def move(sim, kin, twist, steps):
    r = None
    for _ in range(steps):
        r = sim.step(np.linalg.pinv(kin.jacobian(sim.q)) @ np.asarray(twist, dtype=float), DT)
    return r


def grasped(q_grasp) -> PandaSim:
    sim = PandaSim(home=q_grasp)
    sim.set_gripper(True)
    for _ in range(20):
        r = sim.step(np.zeros(7), DT)
        if r.grasped:
            break
    assert sim.held == "cup"
    return sim


def test_closing_away_from_the_cup_grasps_nothing():
    sim = PandaSim()
    sim.set_gripper(True)
    for _ in range(50):
        r = sim.step(np.zeros(7), DT)
    np.testing.assert_array_equal(r.fingers, [FINGER_CLOSED, FINGER_CLOSED])
    assert sim.held is None and sim.task_snapshot(0.0).location == "blue_box"


def test_grasp_stops_the_fingers_at_the_cup_and_carries_it(q_grasp, kin):
    sim = grasped(q_grasp)
    radius = sim.scene.object("cup").size[0] / 2
    np.testing.assert_allclose(sim.fingers, [radius, radius])

    def in_hand():  # the cup's pose in the hand frame
        hand_p, hand_q = sim.hand_pose()
        hand_r = quat_to_mat(hand_q)
        cup = sim.cups["cup"]
        return hand_r.T @ (cup.position - hand_p), hand_r.T @ cup.rotation

    before, cup0 = in_hand(), sim.cups["cup"].position.copy()
    move(sim, kin, [0.1, 0, 0.2, 0, 0, 0], 50)
    assert sim.cups["cup"].position[2] - cup0[2] > 0.09
    for a, b in zip(in_hand(), before, strict=True):  # welded: rigidly with the hand
        np.testing.assert_allclose(a, b, atol=1e-9)
    snap = sim.task_snapshot(1.0)
    assert snap.held and snap.location == "hand" and snap.clearance > 0.05


def test_a_held_cup_cannot_be_pushed_into_the_box(q_grasp, kin):
    sim = grasped(q_grasp)
    r = move(sim, kin, [0, 0, -0.1, 0, 0, 0], 5)
    assert r.collision_refused and {r.contact.body1, r.contact.body2} == {"cup", "blue_box"}
    assert not move(sim, kin, [0, 0, 0.1, 0, 0, 0], 5).collision_refused  # lifting is free


def test_released_cup_falls_and_lands_upright_on_the_table(q_grasp, kin):
    sim = grasped(q_grasp)
    move(sim, kin, [0, 0, 0.2, 0, 0, 0], 50)  # 10 cm up
    move(sim, kin, [-0.2, 0, 0, 0, 0, 0], 50)  # 10 cm back, over the bare table
    move(sim, kin, [0, 0, 0, 0.5, 0, 0], 40)  # tilted 0.2 rad (11°): nothing pours yet
    cup = sim.cups["cup"]
    assert cup.tilt > 0.15 and cup.contents() == {"cup": 1.0}
    sim.set_gripper(False)
    r = sim.step(np.zeros(7), DT)
    assert r.released == "cup" and sim.task_snapshot(0).location == "falling"
    zs = []
    for _ in range(100):
        sim.step(np.zeros(7), DT)
        zs.append(cup.position[2])
    assert all(b <= a for a, b in zip(zs, zs[1:], strict=False))  # straight down, never up
    snap = sim.task_snapshot(1.0)
    assert snap.location == "table" and snap.clearance == pytest.approx(0.0, abs=1e-12)
    assert snap.tilt == pytest.approx(0.0, abs=1e-9) and snap.position[2] == pytest.approx(0.05)


def test_held_volume_matches_the_closed_form():
    r, depth = 0.031, 0.096
    assert held_volume(0.0, r, depth) == pytest.approx(math.pi * r**2 * depth, rel=1e-3)
    for tilt in (0.3, 0.6):  # the surface still above the bottom: a slanted cylinder cut
        assert held_volume(tilt, r, depth) == pytest.approx(
            math.pi * r**2 * (depth - r * math.tan(tilt)), rel=1e-3
        )
    assert held_volume(math.pi / 2, r, depth) == 0.0


def test_steeper_pours_empty_more_and_the_contents_land_below_the_lip(q_grasp, kin):
    poured = []
    for roll in (0.9, 1.2, 1.45):  # rad about the hand's forward axis
        sim = grasped(q_grasp)
        move(sim, kin, [0, 0, 0.2, 0, 0, 0], 50)
        steps = 50
        move(sim, kin, [0, 0, 0, roll / (steps * DT), 0, 0], steps)
        move(sim, kin, [0, 0, 0, 0, 0, 0], 80)  # let it flow and land
        contents = sim.cups["cup"].contents()
        assert contents.get("falling", 0.0) == 0.0
        poured.append(1.0 - contents.get("cup", 0.0))
        # Over the blue box: what left the cup fell on it (or past it, on the table).
        assert set(contents) <= {"cup", "blue_box", "table"}
    assert poured[0] < poured[1] < poured[2]
    assert poured[0] == 0.0 and poured[2] > 0.5


def test_reset_puts_the_cup_back_full_and_counts(q_grasp, kin):
    sim = grasped(q_grasp)
    move(sim, kin, [0, 0, 0.2, 0, 0, 0], 50)
    move(sim, kin, [0, 0, 0, 1.5, 0, 0], 100)
    assert sim.cups["cup"].contents().get("cup", 0.0) < 1.0
    assert sim.resets == 0
    sim.reset()
    snap = sim.task_snapshot(0.0)
    assert sim.resets == 1 and sim.held is None
    assert snap.location == "blue_box" and snap.contents == {"cup": 1.0}
    np.testing.assert_allclose(snap.position, sim.scene.object("cup").position)
    np.testing.assert_array_equal(sim.fingers, [0.04, 0.04])


def test_a_cup_lying_on_the_arm_does_not_freeze_it(kin):
    sim = PandaSim()
    cup = sim.cups["cup"]
    cup.position = sim.hand_pose()[0] + [0.07, 0.0, 0.0]  # fell against link7 (an unheld cup)
    assert sim.contacts(sim.q), "the cup should be touching the arm"
    towards, away = [0.1, 0, 0, 0, 0, 0], [-0.1, 0, 0, 0, 0, 0]
    r = move(sim, kin, towards, 1)  # deeper into it: refused
    assert r.collision_refused and "cup" in (r.contact.body1, r.contact.body2)
    assert not move(sim, kin, away, 1).collision_refused  # out of it: allowed


def test_scene_refuses_contents_on_a_static_object_and_a_graspable_box():
    import yaml

    from actionmap_teleop.resources import config_file
    from actionmap_teleop.sim.scene import parse_scene

    doc = yaml.safe_load(config_file("scene.yaml").read_text())
    box = dict(doc, objects=[dict(doc["objects"][0], graspable=True)])
    with pytest.raises(ValueError, match="must be a cylinder"):
        parse_scene(box)
    red = dict(doc, objects=[dict(doc["objects"][0], contents={"count": 3})])
    with pytest.raises(ValueError, match="only a graspable"):
        parse_scene(red)
    cup = doc["objects"][1]
    bad = dict(doc, objects=[doc["objects"][0], dict(cup, contents={"count": 3, "fill": 1.5})])
    with pytest.raises(ValueError, match="fill"):
        parse_scene(bad)
