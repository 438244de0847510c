"""Geofence geometry: the stored fence items as areas, placed in the local NED frame, and the test
"is this point allowed".

Pure functions and immutable records (no bus, no clock), so the commander's failsafe and the
pre-arm check share one rule, tested without a vehicle.

**The rule** is PX4's (``navigator/geofence.cpp``): with no areas everything is allowed; otherwise
a point is allowed when it lies inside *at least one* inclusion area (if there is any inclusion
area) and inside *no* exclusion area. Areas are polygons (``NAV_FENCE_POLYGON_VERTEX_*``: the
upload carries ``vertex count`` consecutive vertices of the same kind, already checked by
:func:`mavfc.lib.mission_validate.validate_list`) and circles (``NAV_FENCE_CIRCLE_*``, radius in
param1). Return points (``NAV_FENCE_RETURN_POINT``) are not areas and are ignored here.

**Placing**: vertices are converted to local north/east metres around the local origin with
:func:`mavfc.frames.global_to_local_ned`. Over a fence a few kilometres wide the flat-earth error is
centimetres, far below a GPS's.

**Inside a polygon** is the even-odd (ray casting) rule, which needs no winding order: QGroundControl
and MAVSDK upload either. A point exactly on an edge may count either way; fences are never that
precise.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

from mavfc.frames import global_to_local_ned
from mavfc.lib import mission_items as mi
from mavfc.msgs import FenceShape

NE = tuple[float, float]


def shapes_from_items(items: Sequence[mi.RawItem]) -> tuple[FenceShape, ...]:
    """The areas of a validated fence upload (global coordinates, as stored)."""
    out: list[FenceShape] = []
    i, n = 0, len(items)
    while i < n:
        it = items[i]
        c = it.command
        if c in (mi.NAV_FENCE_POLYGON_VERTEX_INCLUSION, mi.NAV_FENCE_POLYGON_VERTEX_EXCLUSION):
            count = max(int(it.param1), 1)
            verts = tuple((v.x, v.y) for v in items[i:i + count])
            out.append(FenceShape(c == mi.NAV_FENCE_POLYGON_VERTEX_INCLUSION, verts))
            i += count
            continue
        if c in (mi.NAV_FENCE_CIRCLE_INCLUSION, mi.NAV_FENCE_CIRCLE_EXCLUSION):
            out.append(FenceShape(c == mi.NAV_FENCE_CIRCLE_INCLUSION, ((it.x, it.y),), it.param1))
        i += 1
    return tuple(out)


def point_in_polygon(n: float, e: float, vertices: Sequence[NE]) -> bool:
    """Even-odd rule: a ray from the point towards +east crosses the boundary an odd number of times."""
    inside = False
    m = len(vertices)
    if m < 3:
        return False
    n1, e1 = vertices[-1]
    for n2, e2 in vertices:
        if (n1 > n) != (n2 > n):  # the edge spans the point's northing
            e_cross = e1 + (n - n1) * (e2 - e1) / (n2 - n1)
            if e < e_cross:
                inside = not inside
        n1, e1 = n2, e2
    return inside


def point_in_circle(n: float, e: float, centre: NE, radius_m: float) -> bool:
    return math.hypot(n - centre[0], e - centre[1]) <= radius_m


class LocalArea(NamedTuple):
    inclusion: bool
    vertices_ne_m: tuple[NE, ...]  # a polygon's vertices, or a circle's centre alone
    radius_m: float = math.nan  # NaN: a polygon

    @property
    def is_circle(self) -> bool:
        return math.isfinite(self.radius_m)

    def contains(self, n: float, e: float) -> bool:
        if self.is_circle:
            return point_in_circle(n, e, self.vertices_ne_m[0], self.radius_m)
        return point_in_polygon(n, e, self.vertices_ne_m)

    @property
    def name(self) -> str:
        return f"{'inclusion' if self.inclusion else 'exclusion'} {'circle' if self.is_circle else 'polygon'}"


class LocalFence(NamedTuple):
    """A fence placed in the local frame; :meth:`violation` is the whole rule."""

    areas: tuple[LocalArea, ...] = ()

    @property
    def empty(self) -> bool:
        return not self.areas

    @property
    def has_inclusion(self) -> bool:
        return any(a.inclusion for a in self.areas)

    def violation(self, n: float, e: float) -> str:
        """"" when (n, e) is allowed, else why not ("outside every inclusion area", "inside exclusion
        circle 2"; areas numbered from 1 in upload order)."""
        for k, a in enumerate(self.areas, 1):
            if not a.inclusion and a.contains(n, e):
                return f"inside {a.name} {k}"
        incl = [a for a in self.areas if a.inclusion]
        if incl and not any(a.contains(n, e) for a in incl):
            return "outside the inclusion fence" if len(incl) == 1 else "outside every inclusion area"
        return ""


def place(shapes: Sequence[FenceShape], ref_lat_deg: float, ref_lon_deg: float) -> LocalFence:
    """The areas in local north/east metres around the origin (``ref_*`` must be finite)."""
    areas = []
    for s in shapes:
        verts = [global_to_local_ned(lat, lon, 0.0, ref_lat_deg, ref_lon_deg, 0.0) for lat, lon in s.vertices_deg]
        areas.append(LocalArea(s.inclusion, tuple((v[0], v[1]) for v in verts), s.radius_m))
    return LocalFence(tuple(areas))
