"""Times for joint points within velocity limits: one trapezoidal profile per path segment.

A segment is a run of joint points q_0..q_n sampled at equal steps of a path parameter s in
[0, 1] (straight finger motion between two plan waypoints). Executors interpolate linearly
between points, so the velocity on chord i is (q_{i+1} - q_i) / dt_i. The cruise rate of s is
set by the worst chord at full joint speed, and s(t) follows a trapezoid (ramp `accel_time`
at both ends, the robot stops at every waypoint). Since ds/dt never exceeds the cruise rate,
no chord exceeds any joint's limit.
"""

from __future__ import annotations

import numpy as np


def trapezoid_times(s: np.ndarray, cruise_time: float, accel_time: float) -> np.ndarray:
    """Times at path parameters s (0..1) of a trapezoidal profile whose cruise segment alone
    would take `cruise_time` (the time at constant peak speed) and ramps `accel_time`."""
    if cruise_time <= 0.0:
        return np.zeros_like(s)
    v = 1.0 / cruise_time  # peak ds/dt
    ta = min(accel_time, cruise_time)  # ramp longer than the cruise: triangle at peak v
    total = cruise_time + ta
    s_ramp = 0.5 * v * ta
    t = np.empty_like(s, dtype=float)
    for k, sk in enumerate(np.clip(s, 0.0, 1.0)):
        if ta > 0.0 and sk < s_ramp:
            t[k] = np.sqrt(2.0 * sk * ta / v)
        elif ta > 0.0 and sk > 1.0 - s_ramp:
            t[k] = total - np.sqrt(2.0 * (1.0 - sk) * ta / v)
        else:
            t[k] = ta + (sk - s_ramp) / v  # cruise (ta = 0: t = s / v)
    return t


def segment_times(q: np.ndarray, s: np.ndarray, v_max: np.ndarray, accel_time: float) -> np.ndarray:
    """Times (from the segment start) for joint points q (n+1, dof) at parameters s (n+1,)."""
    dq = np.abs(np.diff(q, axis=0))  # (n, dof)
    ds = np.diff(s)
    if dq.size == 0 or not np.any(dq > 0):
        return np.zeros(len(s))
    # time each chord needs at full speed, stretched to the whole segment at that s-rate
    chord_time = np.max(dq / v_max, axis=1)  # (n,)
    cruise_time = float(np.max(chord_time / ds))
    return trapezoid_times(s, cruise_time, accel_time)
