"""Longitude and latitude (WGS 84, GeoJSON's default) to local metres and back.

A flat spans 20 m, so a plane tangent at its centre is exact to far below the grid's 7 cm: east
and north metres per degree are the WGS 84 ellipsoid's radii of curvature at the centre's
latitude (prime vertical N cos(lat) for longitude, meridional M for latitude). The map is affine,
so a plan written back in degrees is the local plan under one more affine map.
"""
from __future__ import annotations

import math

A = 6_378_137.0                 # WGS 84 semi-major axis, m (NIMA TR8350.2)
E2 = 6.694_379_990_14e-3        # WGS 84 first eccentricity squared


def metres_per_degree(lat_deg: float) -> tuple[float, float]:
    """(east, north) metres per degree of longitude and of latitude at `lat_deg`.

    >>> [round(v) for v in metres_per_degree(0.0)]
    [111319, 110574]
    """
    s = math.sin(math.radians(lat_deg))
    w = 1 - E2 * s * s
    n, m = A / math.sqrt(w), A * (1 - E2) / w ** 1.5
    return math.radians(1) * n * math.cos(math.radians(lat_deg)), math.radians(1) * m


def local_frame(points) -> tuple[float, float, float, float]:
    """(lon0, lat0, east m/deg, north m/deg) of the tangent plane at the points' bounding-box centre."""
    lons, lats = [p[0] for p in points], [p[1] for p in points]
    lon0, lat0 = (min(lons) + max(lons)) / 2, (min(lats) + max(lats)) / 2
    return (lon0, lat0, *metres_per_degree(lat0))


def to_metres(frame, p) -> tuple[float, float]:
    lon0, lat0, mx, my = frame
    return ((p[0] - lon0) * mx, (p[1] - lat0) * my)


def looks_geographic(points) -> bool:
    """Coordinates that can only be degrees: within longitude and latitude's ranges, spanning less
    than a degree (a district's buildings, not a drawing in metres) and not all near 0."""
    xs, ys = [p[0] for p in points], [p[1] for p in points]
    return (bool(xs) and all(abs(x) <= 180 for x in xs) and all(abs(y) <= 90 for y in ys)
            and max(xs) - min(xs) < 1 and max(ys) - min(ys) < 1 and max(map(abs, xs + ys)) > 1)
