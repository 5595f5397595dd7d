"""visualization_msgs markers of the rod and the target (RViz and Foxglove show MarkerArray)."""
from __future__ import annotations

from geometry_msgs.msg import Point
from visualization_msgs.msg import Marker, MarkerArray

ROD_ID, TARGET_ID = 0, 1


def line_strip(header, ns: str, marker_id: int, y, z, rgba, width: float) -> Marker:
    m = Marker()
    m.header = header
    m.ns, m.id = ns, marker_id
    m.type, m.action = Marker.LINE_STRIP, Marker.ADD
    m.pose.orientation.w = 1.0
    m.scale.x = width
    m.color.r, m.color.g, m.color.b, m.color.a = rgba
    m.points = [Point(x=0.0, y=float(a), z=float(b)) for a, b in zip(y, z, strict=True)]
    return m


def rod_markers(header, p, width: float = 0.01) -> MarkerArray:
    """The rod in blue (the paper's Fig. tracking colour); p (N, 2) [m]. Published by the sim."""
    return MarkerArray(markers=[line_strip(header, "rod", ROD_ID, p[:, 0], p[:, 1], (0.1, 0.3, 0.9, 1.0), width)])


def target_markers(header, p_target, width: float = 0.005) -> MarkerArray:
    """The desired shape in black; p_target (N, 2) [m]. Published by the target's source, on the
    same topic (RViz and Foxglove key markers by namespace and id)."""
    return MarkerArray(markers=[line_strip(header, "target", TARGET_ID, p_target[:, 0], p_target[:, 1],
                                           (0.0, 0.0, 0.0, 0.8), width)])
