"""visualization_msgs/MarkerArray of plain shapes (RViz, Foxglove): `/scene_markers`.

Takes any shapes with the attributes of actionmap_teleop.sim.scene_shapes.Shape (`object`,
`kind` "box" / "cylinder" / "spheres", `position`, `size`, `rgba`, `quaternion` (w, x, y, z),
`points`): one marker each, namespace = the object's name, ids counted per namespace.
The array starts with a DELETEALL, so a republished scene replaces the old one whole
(also for a subscriber that receives only the newest, latched array).
"""

from __future__ import annotations

from collections.abc import Iterable

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

MARKER_TYPES = {"box": Marker.CUBE, "cylinder": Marker.CYLINDER, "spheres": Marker.SPHERE_LIST}


def shape_marker(shape, frame_id: str, stamp: Time, marker_id: int) -> Marker:
    m = Marker()
    m.header.frame_id = frame_id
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


def marker_array(shapes: Iterable, frame_id: str, stamp: Time) -> MarkerArray:
    """A DELETEALL, then one ADD marker per shape."""
    clear = Marker(action=Marker.DELETEALL)
    clear.header.frame_id = frame_id
    clear.header.stamp = stamp
    markers = [clear]
    counts: dict[str, int] = {}
    for shape in shapes:
        n = counts.get(shape.object, 0)
        counts[shape.object] = n + 1
        markers.append(shape_marker(shape, frame_id, stamp, n))
    return MarkerArray(markers=markers)
