"""Comparing car measurements to the wire's resolution, and replaying a source to its end."""

import math

#: Half a bit of each signal on the wire (PROTOCOL.md §6 and the DBC scales).
HALF_BIT = {
    "lat_deg": 0.5e-5 / 60, "lon_deg": 0.5e-5 / 60, "alt_m": 0.005,
    "speed_m_s": 0.005 * 1852 / 3600, "heading_rad": math.radians(0.005),
    "yaw_rate_rad_s": math.radians(0.005), "accel_lon_m_s2": 0.0005, "accel_lat_m_s2": 0.0005,
    "front_left_m_s": 0.005 / 3.6, "front_right_m_s": 0.005 / 3.6,
    "rear_left_m_s": 0.005 / 3.6, "rear_right_m_s": 0.005 / 3.6,
}
EXACT = ("t_us", "satellites", "counter")


def same_measurement(got, want) -> bool:
    """Equal up to the wire's quantisation (half a bit per field), times exactly."""
    if type(got) is not type(want):
        return False
    for name, tol in HALF_BIT.items():
        a, b = getattr(got, name, None), getattr(want, name, None)
        if (a is None) != (b is None):
            return False
        if a is None:
            continue
        diff = a - b
        if name == "heading_rad":
            diff = (diff + math.pi) % (2 * math.pi) - math.pi
        if abs(diff) > tol * (1 + 1e-6) + 1e-12:
            return False
    return all(getattr(got, n, None) == getattr(want, n, None) for n in EXACT)


def mismatches(got, want) -> list[int]:
    """Indices where two measurement lists differ (and a length difference as its index)."""
    pairs = enumerate(zip(got, want, strict=False))
    bad = [i for i, (g, w) in pairs if not same_measurement(g, w)]
    return bad + ([min(len(got), len(want))] if len(got) != len(want) else [])


def replay(source, step_us=10_000, limit_us=10**10):
    """Poll ``source`` every ``step_us`` from 0 until it is done; everything it returned."""
    out, now = [], 0
    while not source.done and now <= limit_us:
        out += source.poll(now)
        now += step_us
    return out
