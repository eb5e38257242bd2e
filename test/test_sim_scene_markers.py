"""sim_robot publishes the study scene as a latched visualization_msgs/MarkerArray on
/scene_markers, in panda_link0: the table, the box, the cup and its contents, the
containers, with sim/scene.py's positions, sizes and colours; it follows the cup and is
republished on reset."""

from __future__ import annotations

import numpy as np
import pytest
from ros_graph import RosGraph
from sim_probe import SimProbe
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker, MarkerArray

from actionmap_teleop.ros import topics
from actionmap_teleop.sim.scene import load_scene


def by_ns(array: MarkerArray) -> dict[str, list[Marker]]:
    out: dict[str, list[Marker]] = {}
    for m in array.markers:
        if m.action == Marker.ADD:
            out.setdefault(m.ns, []).append(m)
    return out


def position(m: Marker) -> np.ndarray:
    return np.array([m.pose.position.x, m.pose.position.y, m.pose.position.z])


def scale(m: Marker) -> np.ndarray:
    return np.array([m.scale.x, m.scale.y, m.scale.z])


def rgba(m: Marker) -> np.ndarray:
    return np.array([m.color.r, m.color.g, m.color.b, m.color.a])


def extent(markers: list[Marker]) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper corners of axis-aligned CUBE markers together."""
    lo = np.min([position(m) - scale(m) / 2 for m in markers], axis=0)
    hi = np.max([position(m) + scale(m) / 2 for m in markers], axis=0)
    return lo, hi


class MarkerLog:
    def __init__(self, g: RosGraph, name: str) -> None:
        self.arrays: list[MarkerArray] = []
        g.node(name).create_subscription(MarkerArray, topics.SCENE_MARKERS, self.arrays.append,
                                         topics.LATCHED_QOS)


def test_late_subscriber_gets_every_scene_object_as_scene_py_builds_it() -> None:
    scene = load_scene()
    with RosGraph() as g:
        SimProbe(g)
        g.spin_for(0.5)  # the markers were published at start-up; nothing has moved since
        log = MarkerLog(g, "late_viewer")
        assert g.spin_until(lambda: bool(log.arrays), 5.0), "a late subscriber got no /scene_markers"
        array = log.arrays[-1]

    assert array.markers[0].action == Marker.DELETEALL  # a republished scene replaces the old one
    assert {m.header.frame_id for m in array.markers} == {"panda_link0"}
    markers = by_ns(array)
    assert set(markers) == {"table"} | {o.name for o in scene.objects}
    for ns, ms in markers.items():
        assert sorted(m.id for m in ms) == list(range(len(ms))), ns

    (table,) = markers["table"]
    assert table.type == Marker.CUBE
    np.testing.assert_allclose(scale(table), scene.table_size)
    np.testing.assert_allclose(position(table), [*scene.table_center_xy, -scene.table_size[2] / 2])
    assert position(table)[2] + scale(table)[2] / 2 == pytest.approx(0.0)  # top z = 0: panda_link0 on it
    np.testing.assert_allclose(rgba(table), scene.table_rgba, atol=1e-6)

    for obj in scene.objects:
        ms = markers[obj.name]
        for m in ms:
            if m.type != Marker.SPHERE_LIST:
                np.testing.assert_allclose(rgba(m), obj.rgba, atol=1e-6, err_msg=obj.name)
        if obj.shape == "box":
            (m,) = ms
            assert m.type == Marker.CUBE
            np.testing.assert_allclose(position(m), obj.position)
            np.testing.assert_allclose(scale(m), obj.size)
        elif obj.shape == "container":  # a floor and four walls that fill the object's box, open at the top
            assert len(ms) == 5 and all(m.type == Marker.CUBE for m in ms)
            lo, hi = extent(ms)
            np.testing.assert_allclose(lo, np.array(obj.position) - np.array(obj.size) / 2, atol=1e-12)
            np.testing.assert_allclose(hi, np.array(obj.position) + np.array(obj.size) / 2, atol=1e-12)
            floor = min(ms, key=lambda m: position(m)[2])
            np.testing.assert_allclose(scale(floor), [obj.size[0], obj.size[1], obj.wall])
            walls = [m for m in ms if m is not floor]
            assert sorted(min(scale(m)[:2]) for m in walls) == [obj.wall] * 4
        elif obj.graspable:  # the cup: a cylinder standing on the box, and its contents inside it
            cup = next(m for m in ms if m.type == Marker.CYLINDER)
            np.testing.assert_allclose(position(cup), obj.position)
            np.testing.assert_allclose(scale(cup), obj.size)
            assert position(cup)[2] - scale(cup)[2] / 2 == pytest.approx(scene.object(obj.stands_on).top)
            (contents,) = [m for m in ms if m.type == Marker.SPHERE_LIST]
            assert len(contents.points) == obj.contents.count
            np.testing.assert_allclose(scale(contents), [2 * obj.contents.radius] * 3)
            np.testing.assert_allclose(rgba(contents), obj.contents.rgba, atol=1e-6)
            pts = np.array([[p.x, p.y, p.z] for p in contents.points])
            offset = pts - np.array(obj.position)
            assert np.all(np.hypot(offset[:, 0], offset[:, 1]) < obj.size[0] / 2)
            assert np.all(np.abs(offset[:, 2]) < obj.size[2] / 2)


def test_markers_follow_the_cup_and_are_republished_on_reset() -> None:
    obj = load_scene().object("cup")
    with RosGraph() as g:
        probe = SimProbe(g)
        log = MarkerLog(g, "viewer")
        assert g.spin_until(lambda: bool(log.arrays), 5.0)
        g.spin_for(0.5)
        assert len(log.arrays) == 1, "republished although nothing moved"

        def cup_x(array: MarkerArray) -> float:
            return position(next(m for m in by_ns(array)["cup"] if m.type == Marker.CYLINDER))[0]

        # Stands in for a grasp and a carry: the cup slides 2 cm along the box top (no fall).
        with probe.robot._lock:
            probe.robot.sim.cups["cup"].position[0] += 0.02
        assert g.spin_until(lambda: abs(cup_x(log.arrays[-1]) - (obj.position[0] + 0.02)) < 1e-9, 2.0), \
            "the markers did not follow the cup"
        contents = next(m for m in by_ns(log.arrays[-1])["cup"] if m.type == Marker.SPHERE_LIST)
        assert np.mean([p.x for p in contents.points]) > obj.position[0] + 0.015, "the contents stayed behind"

        n = len(log.arrays)
        result = g.call(probe.reset_client, Trigger.Request())
        assert result.success
        assert g.spin_until(lambda: len(log.arrays) > n, 2.0), "no markers after the reset"
        assert abs(cup_x(log.arrays[-1]) - obj.position[0]) < 1e-9, "the reset cup is not back in the markers"
