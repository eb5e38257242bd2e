"""visualization_msgs/MarkerArray of plain shapes (RViz, Foxglove): `/scene_markers`.

Takes any shapes with the attributes of actionmap_teleop.sim.scene_shapes.Shape (`object`,
`kind` "box" / "cylinder" / "spheres", `position`, `size`, `rgba`, `quaternion` (w, x, y, z),
`points`): one marker each, namespace = the object's name, ids counted per namespace.
The array starts with a DELETEALL, so a republished scene replaces the old one whole
(also for a subscriber that receives only the newest, latched array). Stamps are zero
by default (use the newest transform), as for static, latched markers.
"""

from __future__ import annotations

from collections.abc import Iterable

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

MARKER_TYPES = {"box": Marker.CUBE, "cylinder": Marker.CYLINDER, "spheres": Marker.SPHERE_LIST}


def shape_marker(shape, frame_id: str, marker_id: int, stamp: Time | None = None) -> Marker:
    """One ADD marker; stamp zero by default: "the newest transform", what a latched marker wants."""
    m = Marker()
    m.header.frame_id = frame_id
    if stamp is not None:
        m.header.stamp = stamp
    m.ns = shape.object
    m.id = marker_id
    m.type = MARKER_TYPES[shape.kind]
    m.action = Marker.ADD
    p = m.pose.position
    p.x, p.y, p.z = (float(v) for v in shape.position)
    w, x, y, z = (float(v) for v in shape.quaternion)
    o = m.pose.orientation
    o.w, o.x, o.y, o.z = w, x, y, z
    m.scale.x, m.scale.y, m.scale.z = (float(v) for v in shape.size)
    r, g, b, a = (float(v) for v in shape.rgba)
    m.color = ColorRGBA(r=r, g=g, b=b, a=a)
    m.points = [Point(x=float(px), y=float(py), z=float(pz)) for px, py, pz in shape.points]
    return m


def shape_markers(shapes: Iterable, frame_id: str, stamp: Time | None = None) -> list[Marker]:
    """One ADD marker per shape, ids counted per namespace (shapes of one object together)."""
    counts: dict[str, int] = {}
    markers = []
    for shape in shapes:
        n = counts.get(shape.object, 0)
        counts[shape.object] = n + 1
        markers.append(shape_marker(shape, frame_id, n, stamp))
    return markers


def marker_array(markers: Iterable[Marker], frame_id: str) -> MarkerArray:
    """A DELETEALL, then the markers (e.g. cached static ones and fresh moving ones)."""
    clear = Marker(action=Marker.DELETEALL)
    clear.header.frame_id = frame_id
    return MarkerArray(markers=[clear, *markers])
