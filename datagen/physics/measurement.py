"""The measurement of a simulated run (docs/model.md §10.4): the ``[measurement]`` chain
and the ``[interference]`` of a config, applied to the clean accelerations, before
any noise; then, where the dynamics ran faster than the record's rate, the
anti-alias filter and the sampling at that rate, and the converter (clipping and
quantization).

Channel i (in CHANNELS order) draws its chain from SeedSequence(measurement.seed,
spawn_key=(i,)), its tones and impulses from SeedSequence(interference.seed,
spawn_key=(i,)) and the healthy machine's modulation, impacts and noise from
spawn_key=(i, 1); the distractor's order is drawn once for the run, from
spawn_key=(DISTRACTOR_STREAM,). Interference amplitudes are relative to the RMS of
that channel as measured (after its chain), of the record itself or of the healthy
machine (interference.reference). With both tables at their defaults the channels
are returned untouched.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Callable

import numpy as np

from .interference import HealthySpec, InterferenceSpec, healthy_sources, interference
from ..dsp.measurement import Chain, ChainRanges, apply_chain, digitize, draw_chain
from ..dsp.resampling import resample
from .model import CHANNELS

if TYPE_CHECKING:
    from .scenario import Interference, Measurement


DISTRACTOR_STREAM = 1000
# A distractor's order lies DISTRACTOR_OFFSET (relative) away from a bearing's line,
# and at least DISTRACTOR_CLEARANCE away from every line, harmonic and shaft order.
DISTRACTOR_OFFSET = (0.05, 0.2)
DISTRACTOR_CLEARANCE = 0.03
DISTRACTOR_TRIES = 64


def _rng(seed: int, *key: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=key))


def chain_ranges(m: "Measurement") -> ChainRanges:
    """The ranges of a ``[measurement]`` table."""
    return ChainRanges(
        resonances=m.resonances,
        resonance_hz=(m.resonance_low_hz, m.resonance_high_hz),
        q=(m.q_low, m.q_high),
        amplification=(m.amplification_low, m.amplification_high),
        highpass_hz=(m.highpass_low_hz, m.highpass_high_hz),
        gain_db=(m.gain_low_db, m.gain_high_db),
        bits=(m.bits_low, m.bits_high),
        clip_level=(m.clip_level_low, m.clip_level_high))


def interference_spec(i: "Interference") -> InterferenceSpec:
    """The spec of an ``[interference]`` table."""
    return InterferenceSpec(
        shaft_harmonics=i.shaft_harmonics, shaft_rel=i.shaft_rel,
        mesh_teeth=i.mesh_teeth, mesh_rel=i.mesh_rel,
        mesh_sideband_rel=i.mesh_sideband_rel, line_hz=i.line_hz,
        line_harmonics=i.line_harmonics, line_rel=i.line_rel,
        impulse_rate_hz=i.impulse_rate_hz, impulse_rel=i.impulse_rel,
        impulse_hz=(i.impulse_low_hz, i.impulse_high_hz),
        impulse_decay_ms=(i.impulse_decay_low_ms, i.impulse_decay_high_ms))


def chains(m: "Measurement", fs: float) -> dict[str, Chain] | None:
    """The chain each channel is measured through at rate fs (Hz, the dynamics' rate:
    the resonances are capped at 0.4 fs); None when the chain is off."""
    if not m.on:
        return None
    ranges = chain_ranges(m)
    return {name: draw_chain(_rng(m.seed, i), fs, ranges) for i, name in enumerate(CHANNELS)}


def distractor_order(seed: int, near_orders: np.ndarray, avoid_orders: np.ndarray) -> float:
    """The distractor's order of the HP shaft: DISTRACTOR_OFFSET away from one of
    near_orders (drawn), at least DISTRACTOR_CLEARANCE (relative) from each of
    avoid_orders; 0 (none) if DISTRACTOR_TRIES draws find none."""
    rng = _rng(seed, DISTRACTOR_STREAM)
    near = np.asarray(near_orders, dtype=float)
    avoid = np.asarray(avoid_orders, dtype=float)
    for _ in range(DISTRACTOR_TRIES):
        offset = rng.uniform(*DISTRACTOR_OFFSET) * rng.choice([-1.0, 1.0])
        order = float(near[rng.integers(len(near))] * (1 + offset))
        if np.all(np.abs(order / avoid - 1) >= DISTRACTOR_CLEARANCE):
            return order
    return 0.0


def healthy_spec(i: "Interference", distractor: float) -> HealthySpec:
    """The healthy machine's sources of an ``[interference]`` table, its distractor at
    the order drawn for the run."""
    return HealthySpec(
        modulation_depth=i.modulation_depth, modulation_harmonics=i.modulation_harmonics,
        looseness_rel=i.looseness_rel, looseness_jitter=i.looseness_jitter,
        process_noise_rel=i.process_noise_rel,
        process_noise_hz=(i.process_noise_low_hz, i.process_noise_high_hz),
        distractor_order=distractor, distractor_rel=i.distractor_rel,
        distractor_modulation=i.distractor_modulation,
        impulse_hz=(i.impulse_low_hz, i.impulse_high_hz),
        impulse_decay_ms=(i.impulse_decay_low_ms, i.impulse_decay_high_ms))


def sensed(m: "Measurement", fs: float, channels: dict[str, np.ndarray]
           ) -> dict[str, np.ndarray]:
    """Each clean channel (n,) at the dynamics' rate fs (Hz) through its sensor and
    mount (its chain's resonances, high-pass and gain); untouched without a chain."""
    drawn = chains(m, fs)
    if drawn is None:
        return channels
    return {name: apply_chain(x, fs, drawn[name]) for name, x in channels.items()}


def sampled(internal_fs: float, fs: float, pad: int, n: int,
            channels: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The channels from internal_fs down to the record's rate fs through an
    anti-alias filter (polyphase, scipy's resample_poly), the n samples after the
    first ``pad`` (at fs) kept; the same channels where the rates are one."""
    if internal_fs == fs:
        return channels
    return {name: resample(x, internal_fs, fs)[pad:pad + n] for name, x in channels.items()}


def interfered(i: "Interference", fs: float, channels: dict[str, np.ndarray],
               rms: list[float], shaft_angles_rad: Callable[[], np.ndarray],
               distractor: float = 0.0) -> dict[str, np.ndarray]:
    """Each sensed channel (n,) at the record's rate fs (Hz) plus its interference and
    what the healthy machine adds, drawn from the channel's index in CHANNELS.

    rms: each channel's RMS the amplitudes are relative to (m/s^2; the record's, or
    the healthy machine's: interference.reference); shaft_angles_rad: gives the HP and
    LP shaft angles (2, n) at the samples (rad), called only when there is interference
    to add; distractor: the order of the HP shaft of the healthy machine's distractor
    (:func:`distractor_order`; 0: none).
    """
    if not i.on:
        return channels
    out = dict(channels)
    index = [list(CHANNELS).index(name) for name in out]
    angles = shaft_angles_rad()
    if i.tones_on:
        added = interference(angles, fs, rms, interference_spec(i),
                             [_rng(i.seed, k) for k in index])
        out = {name: y + extra for (name, y), extra in zip(out.items(), added)}
    if i.healthy_on:
        factor, added = healthy_sources(angles[0], fs, np.asarray(rms),
                                        healthy_spec(i, distractor),
                                        [_rng(i.seed, k, 1) for k in index])
        out = {name: y * f + a for (name, y), f, a in zip(out.items(), factor, added)}
    return out


def converted(m: "Measurement", internal_fs: float, channels: dict[str, np.ndarray]
              ) -> dict[str, np.ndarray]:
    """The channels as each one's converter gives them (clipped and quantized as its
    chain, drawn at the dynamics' rate internal_fs, says); untouched without one."""
    if not (m.on and (m.bits_high or m.clip_level_high)):
        return channels
    drawn = chains(m, internal_fs)
    return {name: digitize(x, drawn[name]) for name, x in channels.items()}
