"""Localized defects as kinematic windows (MODEL.md §4).

A defect is described by *windows*: a ball j of the faulted bearing releases its
contact by ``depth_m`` while the angle ``rate * t + offset`` lies within
``(-half_width, half_width)`` modulo 2 pi. Every window's angle is linear in t,
so its entry and exit times are known in closed form: the integrator splits its
steps there and keeps its order through the jumps (MODEL.md §8).
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from .bearings import Bearing, ball_spin_speed, cage_speed

TWO_PI = 2 * math.pi


@dataclass(frozen=True)
class Windows:
    """Defect windows of one bearing, each (n_windows,): ball index, angular rate
    (rad/s), angle offset at t = 0 (rad), half width (rad); ``depth_m`` is the
    release delta_Dmax (m), the same for every window."""

    ball: np.ndarray
    rate: np.ndarray
    offset: np.ndarray
    half_width: np.ndarray
    depth_m: float

    @classmethod
    def empty(cls) -> "Windows":
        z = np.zeros(0)
        return cls(np.zeros(0, dtype=np.int64), z, z, z, 0.0)


def _sag(radius: float, width: float) -> float:
    """Height of the circular segment of a chord ``width`` in a circle of ``radius``."""
    return radius - math.sqrt(radius ** 2 - (width / 2) ** 2)


def release_depth(kind: str, bearing: Bearing, width_m: float, depth_m: float) -> float:
    """delta_Dmax (m) for a defect of width L_D and depth h0 (MODEL.md §4)."""
    c_dr = _sag(bearing.ball_m / 2, width_m)
    if kind == "inner":
        return min(depth_m, c_dr) + _sag(bearing.inner_race_m / 2, width_m)
    if kind == "outer":
        return max(min(depth_m, c_dr) - _sag(bearing.outer_race_m / 2, width_m), 0.0)
    if kind == "ball":
        return min(depth_m, c_dr)
    raise ValueError(f"unknown defect kind {kind!r}")


def check_fault(fault: dict, bearing: Bearing) -> str | None:
    """Why the ``fault`` table of a config cannot be simulated as labelled on
    ``bearing``, in one line naming its keys, or None when it can.

    A fault's width must be positive and a chord of both the surface it lies on and
    the ball (C_dr), and the defect must release the contact: one that releases
    nothing would write a healthy signal under a fault's label.
    """
    kind = fault["type"]
    if kind == "none":
        return None
    width_m, depth_m = fault["width_mm"] * 1e-3, fault["depth_mm"] * 1e-3
    where = f"fault.width_mm = {fault['width_mm']!r}"
    name = {"inner": "an inner-race", "outer": "an outer-race", "ball": "a ball"}[kind]
    if width_m <= 0:
        return f"{where}: {name} fault needs a width > 0 (fault.type = 'none' is healthy)"
    surface = {"inner": bearing.inner_race_m, "outer": bearing.outer_race_m,
               "ball": bearing.ball_m}[kind]
    limit = min(surface, bearing.ball_m)
    if width_m >= limit:
        return (f"{where}: not less than the {bearing.name} "
                f"{'ball' if limit == bearing.ball_m else 'raceway'} diameter ({limit * 1e3:g} mm)")
    if release_depth(kind, bearing, width_m, depth_m) <= 0:
        why = ("the depth the ball can drop into it, min(depth, C_dr), is no more than the "
               "race's own sag over the width, C_do" if kind == "outer" else "its depth is 0")
        return (f"{where}, fault.depth_mm = {fault['depth_mm']!r}: {name} defect that "
                f"releases no contact ({why})")
    return None


def defect_windows(kind: str, bearing: Bearing, inner_hz: float, outer_hz: float,
                   cage_phase: float, defect_phase: float, width_m: float,
                   depth_m: float) -> Windows:
    """Windows of an inner, outer or ball defect on ``bearing`` with ring speeds in Hz.

    cage_phase: theta_0 (rad); defect_phase: phi_d for a race defect, psi_0 for a
    ball defect (rad); width_m, depth_m: L_D, h0 (m).
    """
    if kind == "none" or width_m == 0.0:
        return Windows.empty()
    depth = release_depth(kind, bearing, width_m, depth_m)
    z = bearing.n_balls
    omega_cage = TWO_PI * cage_speed(bearing, inner_hz, outer_hz)
    balls = np.arange(z)
    if kind in ("inner", "outer"):
        ring = inner_hz if kind == "inner" else outer_hz
        diameter = bearing.inner_race_m if kind == "inner" else bearing.outer_race_m
        half = math.asin(width_m / diameter)
        rate = np.full(z, omega_cage - TWO_PI * ring)
        offset = cage_phase + TWO_PI * balls / z - defect_phase
        return Windows(balls, rate, offset, np.full(z, half), depth)
    # Ball 0 carries the defect: it meets the outer race at psi = 0, the inner at psi = pi.
    half = math.asin(width_m / bearing.ball_m)
    omega_spin = TWO_PI * ball_spin_speed(bearing, inner_hz, outer_hz)
    return Windows(np.zeros(2, dtype=np.int64), np.full(2, omega_spin),
                   np.array([defect_phase, defect_phase - math.pi]), np.full(2, half), depth)


def wrap(angle: np.ndarray) -> np.ndarray:
    """Angle wrapped to (-pi, pi]."""
    return np.pi - np.mod(np.pi - angle, TWO_PI)


def active_at(windows: Windows, t: float) -> np.ndarray:
    """Boolean (n_windows,): which windows are open at time t (s)."""
    return np.abs(wrap(windows.rate * t + windows.offset)) < windows.half_width


def open_at_start(windows: Windows, events: tuple[np.ndarray, np.ndarray, np.ndarray]
                  ) -> np.ndarray:
    """Boolean (n_windows,): which windows are open at t = 0, consistent with ``events``.

    A window whose first event closes it was open; one whose first event opens it was
    closed. Only windows with no event take the angle at t = 0, so that rounding on an
    edge can never leave a window closing before it opened.
    """
    is_open = active_at(windows, 0.0)
    _, index, state = events
    windows_hit, first = np.unique(index, return_index=True)
    is_open[windows_hit] = state[first] == 0
    return is_open


def window_events(windows: Windows, t_end: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All entries and exits in (0, t_end], sorted by time.

    Returns times (s), window indices and the new state (1 open, 0 closed), each (n_events,).
    """
    times, index, state = [], [], []
    for w in range(len(windows.rate)):
        rate = windows.rate[w]
        if rate == 0.0:
            continue
        for edge, opens in ((-windows.half_width[w], rate > 0), (windows.half_width[w], rate < 0)):
            # rate * t + offset = edge + 2 pi n, for t in (0, t_end]
            n_a = (windows.offset[w] - edge) / TWO_PI
            n_b = (rate * t_end + windows.offset[w] - edge) / TWO_PI
            n_lo, n_hi = math.floor(min(n_a, n_b)), math.ceil(max(n_a, n_b))
            n = np.arange(n_lo, n_hi + 1)
            t = (edge + TWO_PI * n - windows.offset[w]) / rate
            t = t[(t > 0.0) & (t <= t_end)]
            times.append(t)
            index.append(np.full(len(t), w, dtype=np.int64))
            state.append(np.full(len(t), 1 if opens else 0, dtype=np.int64))
    if not times:
        return np.zeros(0), np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    times = np.concatenate(times)
    order = np.argsort(times, kind="stable")
    return times[order], np.concatenate(index)[order], np.concatenate(state)[order]
