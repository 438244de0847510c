"""Geofence geometry (mavfc.lib.geofence): polygons, circles, PX4's inclusion/exclusion rule, placing
uploaded items in the local frame."""

from __future__ import annotations

import math

import pytest

from mavfc import frames
from mavfc.lib import mission_items as mi
from mavfc.lib import mission_validate as mv
from mavfc.lib.geofence import LocalArea, LocalFence, place, point_in_circle, point_in_polygon, shapes_from_items

SQUARE = ((-10.0, -10.0), (10.0, -10.0), (10.0, 10.0), (-10.0, 10.0))
L_SHAPE = ((0.0, 0.0), (10.0, 0.0), (10.0, 4.0), (4.0, 4.0), (4.0, 10.0), (0.0, 10.0))  # concave
REF = (47.397742, 8.545594)


@pytest.mark.parametrize("verts", [SQUARE, SQUARE[::-1]])  # either winding order
def test_point_in_convex_polygon(verts) -> None:  # type: ignore[no-untyped-def]
    assert point_in_polygon(0.0, 0.0, verts)
    assert point_in_polygon(9.9, -9.9, verts)
    assert not point_in_polygon(10.1, 0.0, verts)
    assert not point_in_polygon(0.0, -10.5, verts)
    assert not point_in_polygon(30.0, 30.0, verts)


def test_point_in_concave_polygon_and_degenerate() -> None:
    assert point_in_polygon(2.0, 8.0, L_SHAPE) and point_in_polygon(8.0, 2.0, L_SHAPE)
    assert not point_in_polygon(7.0, 7.0, L_SHAPE)  # the notch
    assert not point_in_polygon(0.0, 0.0, ((0.0, 0.0), (1.0, 1.0)))  # two vertices: no area


def test_circle() -> None:
    assert point_in_circle(3.0, 4.0, (0.0, 0.0), 5.0) and not point_in_circle(3.0, 4.1, (0.0, 0.0), 5.0)


def test_px4_rule_any_inclusion_no_exclusion() -> None:
    a = LocalArea(True, SQUARE)
    b = LocalArea(True, ((30.0, 0.0),), 5.0)
    hole = LocalArea(False, ((5.0, 5.0),), 2.0)
    fence = LocalFence((a, b, hole))
    assert fence.violation(0.0, 0.0) == ""
    assert fence.violation(31.0, 1.0) == ""  # inside the second inclusion area only: allowed
    assert fence.violation(20.0, 0.0) == "outside every inclusion area"
    assert fence.violation(5.5, 5.5) == "inside exclusion circle 3"
    assert LocalFence((a,)).violation(0.0, 11.0) == "outside the inclusion fence"
    assert LocalFence((hole,)).violation(100.0, 100.0) == ""  # only exclusions: everywhere else is fine
    assert LocalFence().empty and LocalFence().violation(1e6, 1e6) == ""


def _latlon(n: float, e: float) -> tuple[float, float]:
    lat, lon, _ = frames.local_ned_to_global((n, e, 0.0), REF[0], REF[1], 0.0)
    return lat, lon


def test_items_become_areas_placed_in_the_local_frame() -> None:
    poly = [mi.RawItem(mi.NAV_FENCE_POLYGON_VERTEX_EXCLUSION, 5, 4.0, x=lat, y=lon)
            for lat, lon in (_latlon(n, e) for n, e in SQUARE)]
    circle = mi.RawItem(mi.NAV_FENCE_CIRCLE_INCLUSION, 5, 50.0, x=_latlon(0, 100)[0], y=_latlon(0, 100)[1])
    ret = mi.RawItem(mi.NAV_FENCE_RETURN_POINT, 5, x=REF[0], y=REF[1])
    items = [ret, *poly, circle]
    assert mv.validate_list(items, mi.FENCE)[0] == mv.Result.ACCEPTED
    shapes = shapes_from_items(items)
    assert [(s.inclusion, len(s.vertices_deg)) for s in shapes] == [(False, 4), (True, 1)]
    fence = place(shapes, *REF)
    for (n, e), (pn, pe) in zip(SQUARE, fence.areas[0].vertices_ne_m):
        assert math.hypot(n - pn, e - pe) < 0.01
    assert fence.areas[1].radius_m == 50.0
    assert fence.violation(0.0, 100.0) == ""
    assert fence.violation(0.0, 0.0) == "inside exclusion polygon 1"
    assert fence.violation(0.0, 30.0) == "outside the inclusion fence"
