"""The MuJoCo scene: the Panda from its URDF on the table, the study objects within reach."""

import mujoco
import numpy as np
import pytest
import yaml

from actionmap_teleop.resources import config_file
from actionmap_teleop.robot.panda import ARM_JOINTS, FINGER_JOINTS, READY_POSE, PandaKinematics, joint_limits
from actionmap_teleop.sim.panda_sim import PandaSim
from actionmap_teleop.sim.scene import (
    ROBOT_BODIES,
    TABLE_BODY,
    build_model,
    build_spec,
    load_scene,
    parse_scene,
)


def scene_doc() -> dict:
    return yaml.safe_load(config_file("scene.yaml").read_text())


def test_model_has_the_panda_joints_with_the_urdf_limits():
    model = build_model()
    limits = joint_limits()
    for i, name in enumerate(ARM_JOINTS):
        np.testing.assert_allclose(model.joint(name).range, [limits.lower[i], limits.upper[i]])
    for name in FINGER_JOINTS:
        np.testing.assert_allclose(model.joint(name).range, [0.0, 0.04])
    assert all(model.body(b).id > 0 for b in ROBOT_BODIES)


def test_build_model_is_cached_per_scene():
    assert build_model() is build_model(load_scene())


def test_base_stands_on_the_table_top_at_the_origin():
    model = build_model()
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    link0 = model.body("panda_link0").id
    np.testing.assert_array_equal(data.xpos[link0], np.zeros(3))
    np.testing.assert_array_equal(data.xquat[link0], [1, 0, 0, 0])
    table = model.geom(TABLE_BODY)
    assert data.geom_xpos[table.id][2] + table.size[2] == pytest.approx(0.0)


def test_the_study_objects_are_where_the_config_says():
    scene = load_scene()
    assert {o.name for o in scene.objects} >= {"blue_box", "cup", "red_container", "green_bin"}
    box, cup = scene.object("blue_box"), scene.object("cup")
    assert cup.stands_on == "blue_box" and box.stands_on is None
    assert cup.position[2] - cup.size[2] / 2 == pytest.approx(box.top)
    assert cup.graspable and not box.graspable
    model = build_model()
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    for obj in scene.objects:
        np.testing.assert_allclose(data.xpos[model.body(obj.name).id], obj.position)


def test_every_object_can_be_reached_from_above():
    """The hand, pointing down, reaches 5 cm above each object's top (damped least-squares IK);
    for a stack (the cup on the box), above its top object."""
    kin = PandaKinematics()
    sim = PandaSim()
    _, down = kin.forward(READY_POSE)
    objects = load_scene().objects
    supports = {o.stands_on for o in objects}
    for obj in [o for o in objects if o.name not in supports]:
        target = np.array([obj.position[0], obj.position[1], obj.top + 0.1034 + 0.05])
        q, err = kin.ik(target, down, READY_POSE)
        assert err < 1e-5, f"{obj.name} is out of reach ({err:.3g})"
        assert sim.contacts(q) == [], f"reaching above {obj.name} collides"


def test_home_pose_is_collision_free_with_the_gripper_open_or_closed():
    sim = PandaSim()
    assert sim.contacts(READY_POSE, np.array([0.04, 0.04])) == []
    assert sim.contacts(READY_POSE, np.array([0.0, 0.0])) == []  # the finger pads touch: not a collision


def test_scene_renders_with_lights_and_materials():
    model = build_model()
    assert model.nlight >= 1
    robot = {model.body(b).id for b in ROBOT_BODIES}
    robot_geoms = [i for i in range(model.ngeom) if model.geom_bodyid[i] in robot]
    assert all(model.geom_matid[i] >= 0 for i in robot_geoms)
    assert model.geom("floor").contype == 0 and model.geom("floor").conaffinity == 0


def test_spec_can_be_extended_before_compiling():
    spec = build_spec(load_scene())
    spec.worldbody.add_body(name="marker", pos=[0.4, 0, 0.3]).add_site(name="goal")
    model = spec.compile()
    assert model.site("goal").id >= 0


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d["objects"][1].update({True: "blue_box"}), "unknown key"),  # what `on:` parses to
        (lambda d: d["objects"][0].update({"shape": "sphere"}), "shape"),
        (lambda d: d["objects"][1].update({"stands_on": "nothing"}), "not listed before"),
        (lambda d: d["objects"][0].update({"size": [0.1, 0.1]}), "3 finite"),
        (lambda d: d["objects"][0].update({"name": "table"}), "taken"),
    ],
)
def test_bad_scene_files_are_refused(edit, message):
    doc = scene_doc()
    edit(doc)
    with pytest.raises(ValueError, match=message):
        parse_scene(doc)
