"""One scenario in, named accelerometer channels and their metadata out."""
from __future__ import annotations

from dataclasses import dataclass, field
import math
from pathlib import Path
from typing import Any

import numpy as np

from .bearings import characteristic_frequencies
from .config import ConfigError, load_config
from .defects import active_at, check_width, defect_windows, window_events
from .dynamics import STATUS_NONFINITE, STATUS_OK, integrate
from .equilibrium import static_equilibrium
from .model import BEARING_LOCATIONS, BODY, CHANNELS, N_DOF, Model, build_model


class SimulationDiverged(RuntimeError):
    """The integration produced a non-finite or runaway state."""


@dataclass
class SimResult:
    """channels: name -> (n_samples,) acceleration in m/s^2; states: ``x_rp1``,
    ``vy_bR1``, ... -> (n_samples,) in m or m/s, for the DOFs asked for;
    t: (n_samples,) s, from the end of the settle time; metadata: scalars."""

    channels: dict[str, np.ndarray]
    t: np.ndarray
    metadata: dict[str, Any]
    states: dict[str, np.ndarray] = field(default_factory=dict)


def _state_index(name: str) -> int:
    """Index in the 44-state vector of ``x_rp1``, ``y_c``, ``vx_bR1``, ..."""
    kind, _, body = name.partition("_")
    if body not in BODY or kind not in ("x", "y", "vx", "vy"):
        raise ConfigError(f"state {name!r}: expected x_, y_, vx_ or vy_ followed by one of "
                          + ", ".join(BODY))
    dof = 2 * BODY[body] + (kind[-1] == "y")
    return dof + (N_DOF if kind.startswith("v") else 0)


def fault_metadata(cfg: dict, model: Model) -> dict[str, Any]:
    """The faulted bearing's identity and characteristic frequencies (Hz, orders).

    A healthy scenario reports the frequencies of the bearing at fault.location,
    so that a detector knows where to look.
    """
    fault = cfg["fault"]
    index = BEARING_LOCATIONS.index(fault["location"])
    bearing = model.bearings[index]
    f_in, f_out = model.ring_speeds_hz[index]
    meta = {
        "fault_type": fault["type"],
        "fault_location": fault["location"],
        "bearing_model": bearing.name,
        "fault_width_mm": fault["width_mm"] if fault["type"] != "none" else 0.0,
        "fault_depth_mm": fault["depth_mm"] if fault["type"] != "none" else 0.0,
        "fault_phase_deg": fault["phase_deg"],
        "order_reference_hz": f_in,
    }
    for key, value in characteristic_frequencies(bearing, f_in, f_out).items():
        meta[key if key.endswith("_order") else f"{key}_hz"] = value
    return meta


def simulate(config: str | Path | dict | None = None, overrides: dict[str, Any] | None = None,
             states: tuple[str, ...] = ()) -> SimResult:
    """Simulate one scenario.

    config: a TOML path (read on top of the paper defaults), an already validated
    tree from :func:`load_config`, or None for the paper case; overrides: dotted
    keys to values. states: extra DOFs to record, e.g. ``("y_rR1", "vx_c")``.
    Raises ConfigError for a bad config and SimulationDiverged for a run that blows up.
    """
    cfg = config if isinstance(config, dict) else load_config(config, overrides)
    if isinstance(config, dict) and overrides:
        raise ValueError("pass overrides with a config path, not with a loaded tree")
    model = build_model(cfg)
    sim, fault, op = cfg["simulation"], cfg["fault"], cfg["operating"]

    index = BEARING_LOCATIONS.index(fault["location"])
    bearing = model.bearings[index]
    f_in, f_out = model.ring_speeds_hz[index]
    if fault["type"] != "none":
        problem = check_width(fault["type"], bearing, fault["width_mm"] * 1e-3)
        if problem:
            raise ConfigError(f"fault.width_mm = {fault['width_mm']!r}: {problem}")
    windows = defect_windows(fault["type"], bearing, f_in, f_out,
                             math.radians(op["cage_phase_deg"]), math.radians(fault["phase_deg"]),
                             fault["width_mm"] * 1e-3, fault["depth_mm"] * 1e-3)

    fs = sim["fs_hz"]
    sps = sim["steps_per_sample"]
    h = 1.0 / (fs * sps)
    n_settle = round(sim["settle_s"] * fs)
    n_samples = round(sim["duration_s"] * fs)
    n_steps = (n_settle + n_samples) * sps
    ev_t, ev_w, ev_state = window_events(windows, n_steps * h)

    z_max = model.ball_cos.shape[1]
    count = np.zeros(z_max, dtype=np.int64)
    np.add.at(count, windows.ball[active_at(windows, 0.0)], 1)
    release0 = np.zeros((4, z_max))
    release0[index, count > 0] = windows.depth_m

    q0 = static_equilibrium(model, release0)
    y = np.concatenate([q0, np.zeros(N_DOF)])
    acc_dofs = np.array([2 * BODY[body] + axis for body, axis in CHANNELS.values()], dtype=np.int64)
    state_idx = np.array([_state_index(s) for s in states], dtype=np.int64)
    acc, rec, status, t_fail = integrate(
        y, h, n_steps, sps, n_settle * sps, n_samples, model.angle_rate, model.angle_phase,
        ev_t, ev_w, ev_state, windows.ball, index, windows.depth_m, count,
        sim["split_at_defect_edges"], acc_dofs, state_idx, sim["max_displacement_m"],
        model.kernel_args())
    if status != STATUS_OK:
        why = ("the state became non-finite" if status == STATUS_NONFINITE else
               f"a bearing displacement exceeded simulation.max_displacement_m = "
               f"{sim['max_displacement_m']:g} m")
        raise SimulationDiverged(f"simulation diverged at t = {t_fail:.6f} s: {why}; "
                                 "try more simulation.steps_per_sample or check the parameters")

    metadata = {
        "fs": fs,
        "n_samples": n_samples,
        "hp_speed_hz": op["hp_speed_hz"],
        "lp_speed_hz": op["hp_speed_hz"] / op["speed_ratio"],
        "hp_speed_rpm": op["hp_speed_hz"] * 60.0,
        "lp_speed_rpm": op["hp_speed_hz"] / op["speed_ratio"] * 60.0,
        "speed_ratio": op["speed_ratio"],
        **fault_metadata(cfg, model),
    }
    channels = {name: acc[:, i].copy() for i, name in enumerate(CHANNELS)}
    recorded = {name: rec[:, i].copy() for i, name in enumerate(states)}
    t = np.arange(n_samples) / fs
    return SimResult(channels=channels, t=t, metadata=metadata, states=recorded)
