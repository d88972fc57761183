"""One scenario in, named accelerometer channels and their metadata out."""
from __future__ import annotations

from dataclasses import dataclass, field, replace
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from ..validation import ConfigError
from .bearings import characteristic_frequencies
from .defects import Windows, open_at_start, window_events
from .dynamics import SMALL_ANGLE, STATUS_NONFINITE, STATUS_OK, _integrate
from .equilibrium import static_equilibrium
from .faults import HEALTHY, fault_kind
from .kinematics import Kinematics, build_kinematics
from .measurement import converted, distractor_order, interfered, sampled, sensed
from .model import BEARING_LOCATIONS, BODY, CHANNELS, N_DOF, Model, build_model
from .scenario import Scenario
from .speed import profile_of


class SimulationDiverged(RuntimeError):
    """The integration produced a non-finite or runaway state."""


@dataclass
class SimResult:
    """channels: name -> (n_samples,) acceleration in m/s^2; states: ``x_rp1``,
    ``vy_bR1``, ... -> (n_samples,) in m or m/s, for the DOFs asked for;
    t: (n_samples,) s, from the end of the settle time; metadata: scalars;
    sensed_rms: name -> the channel's RMS (m/s^2) through its sensor, before any
    interference (what the interference's amplitudes are relative to)."""

    channels: dict[str, np.ndarray]
    t: np.ndarray
    metadata: dict[str, Any]
    states: dict[str, np.ndarray] = field(default_factory=dict)
    sensed_rms: dict[str, float] = field(default_factory=dict)


def _state_index(name: str) -> int:
    """Index in the 44-state vector of ``x_rp1``, ``y_c``, ``vx_bR1``, ..."""
    kind, _, body = name.partition("_")
    if body not in BODY or kind not in ("x", "y", "vx", "vy"):
        raise ConfigError(f"state {name!r}: expected x_, y_, vx_ or vy_ followed by one of "
                          + ", ".join(BODY))
    dof = 2 * BODY[body] + (kind[-1] == "y")
    return dof + (N_DOF if kind.startswith("v") else 0)


def effective_lines(lines: dict, outer_hz: float, mean_slip: float) -> dict:
    """BPFI, BPFO, BSF and FTF (Hz) as a cage that lags by ``mean_slip`` makes them
    (docs/model.md §10.1), from the kinematic ``lines`` (characteristic_frequencies) of a
    bearing whose outer ring turns at outer_hz."""
    return {"bpfi": lines["bpfi"] + mean_slip * lines["bpfo"],
            "bpfo": lines["bpfo"] * (1 - mean_slip),
            "bsf": lines["bsf"] * (1 - mean_slip),
            "ftf": lines["ftf"] - mean_slip * (lines["ftf"] - outer_hz)}


def fault_metadata(scenario: Scenario, model: Model, kinematics: Kinematics,
                   hp_speed_hz: float) -> dict[str, Any]:
    """The faulted bearing's identity and characteristic frequencies (Hz at the mean
    speed hp_speed_hz, orders), the ground truth (a healthy scenario reports those of
    the bearing at fault.location), the same lines with the run's mean slip (the
    *_eff_hz), and ``machine_bearings``, every position's, which is what a detector
    may read: it says nothing of the fault."""
    fault = scenario.fault
    index = BEARING_LOCATIONS.index(fault.location)
    bearing = model.bearings[index]
    if kinematics.steady:
        f_in, f_out = model.ring_speeds_hz[index]
    else:
        f_in, f_out = (order * hp_speed_hz for order in model.ring_orders[index])
    meta = {
        "fault_type": fault.type,
        "fault_location": fault.location,
        "bearing_model": bearing.name,
        "fault_width_mm": 0.0 if fault.healthy else fault.width_mm,
        "fault_depth_mm": 0.0 if fault.healthy else fault.depth_mm,
        "fault_phase_deg": fault.phase_deg,
        "machine_bearings": model.machine_bearings(),
    }
    lines = characteristic_frequencies(bearing, f_in, f_out)
    for key, value in lines.items():
        meta[key if key.endswith("_order") else f"{key}_hz"] = value
    for name, value in effective_lines(lines, f_out, kinematics.mean_slip).items():
        meta[f"{name}_eff_hz"] = value
    return meta


# With oversampling, the dynamics are recorded this many samples (at the record's rate)
# before and after the record, so that the anti-alias filter has settled at both ends.
PAD_SAMPLES = 64


@dataclass
class Prepared:
    """A scenario made ready for an integrator: the model, the defect windows and
    their events over the whole run, the initial state and the sample grid (fs: the
    dynamics' rate; the integrator records n_samples from sample n_settle: the record
    and, with oversampling, ``pad`` samples of it either side)."""

    scenario: Scenario
    model: Model
    kinematics: Kinematics
    windows: Windows
    fault_bearing: int
    fs: float
    steps_per_sample: int
    n_settle: int
    n_samples: int
    events: tuple[np.ndarray, np.ndarray, np.ndarray]
    open_count: np.ndarray      # (z_max,) windows open per ball at t = 0
    y0: np.ndarray              # (44,) static equilibrium, at rest
    pad: int = 0                # samples (at the dynamics' rate) recorded either side

    @property
    def step_s(self) -> float:
        return 1.0 / (self.fs * self.steps_per_sample)

    @property
    def n_steps(self) -> int:
        return (self.n_settle + self.n_samples) * self.steps_per_sample

    @property
    def sample_times(self) -> np.ndarray:
        """Times (s, from the start at rest) of the recorded samples, (n_samples,)."""
        return (self.n_settle + np.arange(self.n_samples)) / self.fs


def prepare(scenario: Scenario) -> Prepared:
    """Build the model, its kinematics, the defect windows and the static equilibrium
    of a scenario."""
    model = build_model(scenario)
    sim, fault, op = scenario.simulation, scenario.fault, scenario.operating
    fs, q = sim.internal_fs_hz, sim.internal_factor
    start = round(sim.settle_s * fs)            # the record's first sample
    pad = 0 if q == 1 else q * min(PAD_SAMPLES, start // q)
    n_settle, n_samples = start - pad, sim.n_samples * q + 2 * pad
    kinematics = build_kinematics(scenario, model, start, n_settle + n_samples)
    z_max = model.ball_cos.shape[1]
    offsets = kinematics.ball_offsets(z_max)
    if offsets.any():
        model = model.with_ball_offsets(offsets)
    index = BEARING_LOCATIONS.index(fault.location)
    windows = fault_kind(fault.type).windows(
        model.bearings[index], kinematics.motions[index], math.radians(op.cage_phase_deg),
        math.radians(fault.phase_deg), fault.width_mm * 1e-3, fault.depth_mm * 1e-3)
    t_end = (n_settle + n_samples) / fs
    events = window_events(windows, t_end)
    count = np.zeros(z_max, dtype=np.int64)
    np.add.at(count, windows.ball[open_at_start(windows, events)], 1)
    release0 = np.zeros((4, z_max))
    release0[index, count > 0] = windows.depth_m
    q0 = static_equilibrium(model, release0, np.array([a(0.0) for a in kinematics.angles]))
    return Prepared(scenario=scenario, model=model, kinematics=kinematics, windows=windows,
                    fault_bearing=index, fs=fs, steps_per_sample=sim.steps_per_sample,
                    n_settle=n_settle, n_samples=n_samples, events=events, open_count=count,
                    y0=np.concatenate([q0, np.zeros(N_DOF)]), pad=pad)


def acc_dofs() -> np.ndarray:
    """DOF indices (22-vector) of the measured channels, in CHANNELS order."""
    return np.array([2 * BODY[body] + axis for body, axis in CHANNELS.values()], dtype=np.int64)


def integrate_prepared(prep: Prepared, states: tuple[str, ...] = (),
                       split: bool | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Run the numba RK4 (:mod:`.dynamics`) on a prepared scenario.

    Parameters
    ----------
    prep : Prepared
        What :func:`prepare` made of a scenario.
    states : tuple of str
        Degrees of freedom to record besides the accelerations (``x_rp1``, ``vy_c``).
    split : bool, optional
        Split the steps at the defect's edges (None: simulation.split_at_defect_edges).

    Returns
    -------
    acc : ndarray, shape (n_samples, 6)
        The channels' accelerations (m/s^2), in CHANNELS order.
    states : ndarray, shape (n_samples, len(states))
        The states asked for (m or m/s).

    Raises
    ------
    SimulationDiverged
        A state that becomes non-finite, or a bearing displacement beyond
        simulation.max_displacement_m.
    """
    if prep.y0.shape != (2 * N_DOF,) or not np.isfinite(prep.y0).all():
        raise ValueError(f"prepared state y0: expected {2 * N_DOF} finite values")
    sim = prep.scenario.simulation
    split = sim.split_at_defect_edges if split is None else split
    state_idx = np.array([_state_index(s) for s in states], dtype=np.int64)
    ev_t, ev_w, ev_state = prep.events
    kin, model = prep.kinematics, prep.model
    if kin.steady:
        rates, phases = kin.steady_rates()
        unbalance = model.steady_unbalance()
        tracks = (np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros((0, 4, 6)),
                  np.zeros((0, 2, 2)), model.unbalance_kg_m, True)
    else:
        rates, phases, unbalance = np.zeros(6), np.zeros(6), np.zeros((2, 2))
        *tracks, turn_rad = kin.kernel_tracks(prep.steps_per_sample)
        tracks = (*tracks, model.unbalance_kg_m, turn_rad < SMALL_ANGLE)
    acc, rec, status, t_fail = _integrate(
        prep.y0.copy(), prep.step_s, prep.n_steps, prep.steps_per_sample,
        prep.n_settle * prep.steps_per_sample, prep.n_samples, rates, phases, unbalance,
        tracks, ev_t, ev_w, ev_state, prep.windows.ball, prep.fault_bearing,
        prep.windows.depth_m, prep.open_count.copy(), split, acc_dofs(), state_idx,
        sim.max_displacement_m, model.kernel_args())
    if status != STATUS_OK:
        why = ("the state became non-finite" if status == STATUS_NONFINITE else
               f"a bearing displacement exceeded simulation.max_displacement_m = "
               f"{sim.max_displacement_m:g} m")
        raise SimulationDiverged(f"simulation diverged at t = {t_fail:.6f} s: {why}; "
                                 "try more simulation.steps_per_sample or check the parameters")
    return acc, rec


# Bytes a simulation holds per recorded sample and signal: the float64 accelerations
# and states, their copies as channels, and the record (float32) and its plot.
BYTES_PER_SIGNAL_SAMPLE = 32


def available_memory_bytes() -> int:
    """This machine's memory available to a new allocation (MemAvailable; the free
    pages where /proc/meminfo is absent)."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except OSError:
        pass
    return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_AVPHYS_PAGES")


def memory_problem(prep: "Prepared", n_states: int) -> str | None:
    """Why a scenario would not fit in memory, in one line, or None."""
    needed = prep.n_samples * (len(CHANNELS) + n_states + 1) * BYTES_PER_SIGNAL_SAMPLE
    available = available_memory_bytes()
    if needed > available:
        return (f"simulation.duration_s x simulation.fs_hz = {prep.n_samples} samples: about "
                f"{needed / 1e9:.3g} GB to simulate, {available / 1e9:.3g} GB available; "
                "simulate shorter records (a sweep of several runs holds one at a time)")
    return None


def simulate(scenario: Scenario, states: tuple[str, ...] = (),
             channels: tuple[str, ...] | None = None,
             reference_rms: dict[str, float] | None = None) -> SimResult:
    """Simulate one scenario (:func:`datagen.simulate` reads one from a config first).

    Parameters
    ----------
    scenario : Scenario
        Every parameter of the run (:func:`datagen.config.load_config`).
    states : tuple of str
        Extra degrees of freedom to record, e.g. ``("y_rR1", "vx_c")``.
    channels : tuple of str, optional
        The measured channels to give (default all, CHANNELS); each is what it would
        be among all of them.
    reference_rms : dict, optional
        Each channel's RMS (m/s^2) the interference's amplitudes are relative to, where
        ``interference.reference`` is "healthy" and the run has a defect: the
        ``sensed_rms`` of the same run without it (default: that run is simulated
        here for it).

    Returns
    -------
    SimResult
        The six accelerometer channels (m/s^2), the times, the record's metadata
        (rate, speeds, the fault and its bearing's lines), the states asked for and
        the channels' RMS as sensed.

    Raises
    ------
    ConfigError
        A scenario that would not fit in memory, or an unknown state.
    SimulationDiverged
        A run whose state becomes non-finite or runs away.
    """
    prep, at_fs, recorded = _sensed_run(scenario, states, channels)
    op, kin, sim = scenario.operating, prep.kinematics, scenario.simulation
    fs, q, n = sim.fs_hz, sim.internal_factor, sim.n_samples
    # The record's samples, at its rate (the dynamics ran q times faster, pad more).
    times = (prep.n_settle + prep.pad + q * np.arange(n)) / prep.fs
    # The record's speed is its mean; the tachometer gives it per sample where it varies.
    hp_hz = op.hp_speed_hz if kin.steady else kin.mean_hp_hz(times[0], times[-1] + 1 / fs)
    constant = profile_of(scenario.speed).constant
    metadata = {
        "fs": fs,
        "n_samples": n,
        "hp_speed_hz": hp_hz,
        "lp_speed_hz": hp_hz / op.speed_ratio,
        "tacho_hz": None if constant else kin.hp_hz(times),
        **fault_metadata(scenario, prep.model, kin, hp_hz),
    }
    sensed_rms = {name: math.sqrt(float(np.mean(np.square(x)))) for name, x in at_fs.items()}
    reference = sensed_rms
    if (scenario.interference.on and scenario.interference.reference == "healthy"
            and not scenario.fault.healthy):
        reference = reference_rms if reference_rms is not None else simulate(
            scenario.replace(fault=replace(scenario.fault, type=HEALTHY)),
            channels=tuple(at_fs)).sensed_rms
    # Then what is added to the signal (at the record's rate), then the converter.
    measured = interfered(scenario.interference, fs, at_fs, [reference[name] for name in at_fs],
                          lambda: np.stack([a(times) for a in kin.angles[4:]]),
                          run_distractor_order(scenario, prep.model))
    return SimResult(channels=converted(scenario.measurement, prep.fs, measured),
                     t=np.arange(n) / fs, metadata=metadata, states=recorded,
                     sensed_rms=sensed_rms)


def _sensed_run(scenario: Scenario, states: tuple[str, ...],
                channels: tuple[str, ...] | None
                ) -> tuple[Prepared, dict[str, np.ndarray], dict[str, np.ndarray]]:
    """A scenario prepared and integrated, its channels through their sensors (its
    chain) at the dynamics' rate, then through the converter's anti-alias filter at
    the record's rate, (n_samples,) each; and the states asked for."""
    prep = prepare(scenario)
    problem = memory_problem(prep, len(states))
    if problem:
        raise ConfigError(problem)
    acc, rec = integrate_prepared(prep, states)
    sim = scenario.simulation
    fs, q, n = sim.fs_hz, sim.internal_factor, sim.n_samples
    names = [name for name in CHANNELS if channels is None or name in channels]
    clean = {name: acc[:, list(CHANNELS).index(name)].copy() for name in names}
    at_fs = sampled(prep.fs, fs, prep.pad // q, n, sensed(scenario.measurement, prep.fs, clean))
    recorded = {name: rec[prep.pad::q, i][:n].copy() for i, name in enumerate(states)}
    return prep, at_fs, recorded


def run_distractor_order(scenario: Scenario, model: Model) -> float:
    """The order of the HP shaft of the run's distractor (measurement.distractor_order):
    near a line of one of the machine's bearings (BPFI, BPFO, 2 x BSF), off every line
    of every bearing (and their first three harmonics, FTF, BSF) and the first ten
    orders of both shafts; 0 without a distractor."""
    i = scenario.interference
    if not (i.distractor_rel > 0 or i.distractor_modulation > 0):
        return 0.0
    bearings = model.machine_bearings()
    near = [order for b in bearings for order in (b.bpfi_order, b.bpfo_order, 2 * b.bsf_order)]
    lines = [k * order for b in bearings for order in (b.bpfi_order, b.bpfo_order, b.bsf_order,
                                                       2 * b.bsf_order, b.ftf_order)
             for k in (1, 2, 3)]
    shafts = [k * r for r in (1.0, 1.0 / scenario.operating.speed_ratio) for k in range(1, 11)]
    return distractor_order(i.seed, np.array(near), np.array(lines + shafts))
