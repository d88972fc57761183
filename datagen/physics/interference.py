"""Interference that is not a bearing fault (docs/model.md §10.4): tones at the shaft
harmonics, a gear-mesh-like tone with shaft sidebands, the mains line frequency and
its harmonics, and impulses at Poisson times, each a decaying resonance; and what a
healthy machine adds besides (:class:`HealthySpec`): the shaft's modulation of the
whole response (unbalance, misalignment, looseness), once-per-revolution looseness
impacts, broadband process noise, and a distractor, impacts and a modulation at an
order near a bearing's line but not on it.

Amplitudes are relative to a reference RMS (the clean signal's); every random
choice (amplitudes, phases, impulse times, frequencies, decays) comes from a numpy
Generator. Tones that follow a shaft take its angle per sample, so that they follow
a varying speed.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from scipy import signal

from ..dsp.errors import SignalError, check_rate

TWO_PI = 2 * math.pi
IMPULSE_SPAN_DECAYS = 12    # an impulse is cut after this many decay times


@dataclass(frozen=True)
class InterferenceSpec:
    """What to add, amplitudes relative to the reference RMS.

    shaft_harmonics: tones at k f_HP and k f_LP for k = 1..shaft_harmonics, each of
    amplitude shaft_rel x U(0, 1); mesh_teeth: a tone at mesh_teeth x f_LP (0: none)
    of amplitude mesh_rel, with sidebands at +-f_LP of mesh_sideband_rel times it;
    line_hz (0: none): line_harmonics tones at h line_hz, each line_rel x U(0, 1);
    impulse_rate_hz: Poisson rate of impulses (per s), each a decaying sinusoid of
    peak impulse_rel x U(0.5, 1), frequency log-uniform in impulse_hz (capped at
    0.4 fs) and decay time uniform in impulse_decay_ms. Every phase is uniform.
    """

    shaft_harmonics: int = 0
    shaft_rel: float = 0.0
    mesh_teeth: int = 0
    mesh_rel: float = 0.0
    mesh_sideband_rel: float = 0.0
    line_hz: float = 0.0
    line_harmonics: int = 1
    line_rel: float = 0.0
    impulse_rate_hz: float = 0.0
    impulse_rel: float = 0.0
    impulse_hz: tuple[float, float] = (1000.0, math.inf)
    impulse_decay_ms: tuple[float, float] = (1.0, 5.0)


def harmonics(angle_rad: np.ndarray, first_order: int, amplitudes: np.ndarray,
              phases_rad: np.ndarray, fs: float) -> np.ndarray:
    """sum_j amplitudes[..., j] cos((first_order + j) angle_rad + phases_rad[..., j]):
    tones at consecutive orders of one angle (n,) in rad; amplitudes and phases
    (..., k), (..., n) out. Orders whose mean frequency is fs / 2 or more (they would
    alias) are left out. Summed as the real part of a polynomial in exp(i angle)
    (Horner's rule, in place), so no tone needs a cosine."""
    n = angle_rad.shape[-1]
    mean_hz = abs(angle_rad[-1] - angle_rad[0]) / max(n - 1, 1) * fs / TWO_PI
    orders = first_order + np.arange(np.shape(amplitudes)[-1])
    coef = np.where(orders * mean_hz < fs / 2, amplitudes, 0.0) * np.exp(1j * phases_rad)
    turn = np.exp(1j * angle_rad)
    total = np.broadcast_to(coef[..., -1:], (*coef.shape[:-1], n)).astype(complex)
    for j in range(coef.shape[-1] - 2, -1, -1):
        total *= turn
        total += coef[..., j:j + 1]
    total *= turn if first_order == 1 else np.exp(1j * first_order * angle_rad)
    return total.real


def impulses(n: int, fs: float, rate_hz: float, peak: float, freq_hz: tuple[float, float],
             decay_ms: tuple[float, float], rng: np.random.Generator) -> np.ndarray:
    """Impulses that are not a fault: decaying sinusoids at Poisson times.

    Parameters
    ----------
    n : int
        Samples.
    fs : float
        Rate (Hz).
    rate_hz : float
        Poisson rate of the impulses (per second).
    peak : float
        Each impulse's peak is peak x U(0.5, 1).
    freq_hz : (low, high)
        Ringing frequency, log-uniform (the top capped at 0.4 fs).
    decay_ms : (low, high)
        Decay time, uniform (ms).
    rng : numpy.random.Generator
        Every draw.

    Returns
    -------
    ndarray of shape (n,)
        Every impulse starts at a sample.
    """
    out = np.zeros(n)
    count = rng.poisson(rate_hz * n / fs)
    starts = np.sort(rng.integers(0, n, count))
    low, high = freq_hz[0], min(freq_hz[1], 0.4 * fs)
    if count and not 0 < low <= high:
        raise SignalError(f"impulse frequencies from {low:g} Hz: expected above 0 and at most "
                          f"0.4 fs = {0.4 * fs:g} Hz")
    for start in starts:
        f = math.exp(rng.uniform(math.log(low), math.log(high)))
        tau = rng.uniform(*decay_ms) * 1e-3
        amplitude = peak * rng.uniform(0.5, 1.0)
        t = np.arange(min(n - start, math.ceil(IMPULSE_SPAN_DECAYS * tau * fs))) / fs
        out[start:start + len(t)] += amplitude * np.exp(-t / tau) * np.sin(
            TWO_PI * f * t + rng.uniform(0, TWO_PI))
    return out


def interference(shaft_angles_rad: np.ndarray, fs: float, rms: np.ndarray,
                 spec: InterferenceSpec, rngs: list[np.random.Generator]) -> np.ndarray:
    """The interference of c channels (docs/model.md §10.4).

    Parameters
    ----------
    shaft_angles_rad : array_like of shape (2, n)
        The HP and LP shaft angles at each sample (rad), shared by the channels, so
        that the shaft tones follow a varying speed.
    fs : float
        Rate (Hz).
    rms : array_like of shape (c,)
        Each channel's reference for the relative amplitudes.
    spec : InterferenceSpec
        What to add.
    rngs : list of c numpy.random.Generator
        Channel i draws from rngs[i].

    Returns
    -------
    ndarray of shape (c, n)
        To add to the channels.
    """
    fs = check_rate(fs)
    hp, lp = np.asarray(shaft_angles_rad, dtype=float)
    rms = np.asarray(rms, dtype=float)[:, None]
    n, c = hp.shape[-1], len(rngs)
    out = np.zeros((c, n))
    k = spec.shaft_harmonics
    if k:
        amplitudes = spec.shaft_rel * rms * np.stack([g.uniform(0, 1, 2 * k) for g in rngs])
        phases = np.stack([g.uniform(0, TWO_PI, 2 * k) for g in rngs])
        out += harmonics(hp, 1, amplitudes[:, :k], phases[:, :k], fs)
        out += harmonics(lp, 1, amplitudes[:, k:], phases[:, k:], fs)
    if spec.mesh_teeth:
        side = spec.mesh_sideband_rel
        out += harmonics(lp, spec.mesh_teeth - 1, spec.mesh_rel * rms * np.array([side, 1.0, side]),
                         np.stack([g.uniform(0, TWO_PI, 3) for g in rngs]), fs)
    if spec.line_hz:
        h = spec.line_harmonics
        out += harmonics(TWO_PI * spec.line_hz * np.arange(n) / fs, 1,
                         spec.line_rel * rms * np.stack([g.uniform(0, 1, h) for g in rngs]),
                         np.stack([g.uniform(0, TWO_PI, h) for g in rngs]), fs)
    if spec.impulse_rate_hz:
        for i, g in enumerate(rngs):
            out[i] += impulses(n, fs, spec.impulse_rate_hz, spec.impulse_rel * rms[i, 0],
                               spec.impulse_hz, spec.impulse_decay_ms, g)
    return out


@dataclass(frozen=True)
class HealthySpec:
    """What a healthy machine adds to each channel, amplitudes relative to its RMS.

    modulation_depth: the response is multiplied by 1 + sum_k a_k cos(k phi_HP + psi_k)
    for k = 1..modulation_harmonics, a_k = modulation_depth U(0, 1) / k (shaft
    modulation: unbalance, misalignment, looseness); looseness_rel: an impact once per
    HP revolution (at a drawn angle, each jittered by looseness_jitter of a revolution,
    Gaussian), peak looseness_rel U(0.7, 1), ringing at a frequency drawn log-uniform
    from impulse_hz with a decay drawn from impulse_decay_ms; process_noise_rel:
    Gaussian noise of that RMS through a second-order band-pass one octave either side
    of a centre drawn log-uniform in process_noise_hz (broadband flow or combustion
    noise); distractor_order: an order of the HP shaft (0: none) at which impacts of
    peak distractor_rel ring (as looseness does) and the response is modulated by
    distractor_modulation: a periodic source near a bearing's line but not on it.
    """

    modulation_depth: float = 0.0
    modulation_harmonics: int = 0
    looseness_rel: float = 0.0
    looseness_jitter: float = 0.0
    process_noise_rel: float = 0.0
    process_noise_hz: tuple[float, float] = (200.0, math.inf)
    distractor_order: float = 0.0
    distractor_rel: float = 0.0
    distractor_modulation: float = 0.0
    impulse_hz: tuple[float, float] = (1000.0, math.inf)
    impulse_decay_ms: tuple[float, float] = (1.0, 5.0)

    @property
    def on(self) -> bool:
        return (self.modulation_depth > 0 and self.modulation_harmonics > 0
                or self.looseness_rel > 0 or self.process_noise_rel > 0
                or self.distractor_order > 0 and (self.distractor_rel > 0
                                                  or self.distractor_modulation > 0))


def _loguniform(rng: np.random.Generator, low: float, high: float) -> float:
    return float(math.exp(rng.uniform(math.log(low), math.log(high))))


def _ringing_range(freq_hz: tuple[float, float], fs: float, what: str) -> tuple[float, float]:
    low, high = freq_hz[0], min(freq_hz[1], 0.4 * fs)
    if not 0 < low <= high:
        raise SignalError(f"{what} frequencies from {low:g} Hz: expected above 0 and at most "
                          f"0.4 fs = {0.4 * fs:g} Hz")
    return low, high


def periodic_impacts(angle_rad: np.ndarray, order: float, fs: float, peak: float,
                     freq_hz: tuple[float, float], decay_ms: tuple[float, float],
                     jitter_rev: float, rng: np.random.Generator) -> np.ndarray:
    """(n,) an impact each time order x angle_rad (n,) passes a whole turn past a drawn
    angle, each jittered by jitter_rev of a turn (Gaussian) and of peak peak U(0.7, 1),
    all ringing at one frequency drawn log-uniform from freq_hz (capped at 0.4 fs) with
    one decay drawn uniform from decay_ms."""
    n = angle_rad.shape[-1]
    low, high = _ringing_range(freq_hz, fs, "impact")
    f = _loguniform(rng, low, high)
    tau = rng.uniform(*decay_ms) * 1e-3
    turns = order * np.asarray(angle_rad, dtype=float) / TWO_PI + rng.uniform(0, 1)
    passes = np.flatnonzero(np.diff(np.floor(turns)) != 0) + 1
    rate = abs(turns[-1] - turns[0]) / max(n - 1, 1)        # turns per sample
    shift = np.rint(rng.normal(0.0, jitter_rev, len(passes)) / max(rate, 1e-12)) \
        if jitter_rev > 0 else np.zeros(len(passes))
    starts = np.clip(passes + shift.astype(np.int64), 0, n - 1)
    length = min(n, math.ceil(IMPULSE_SPAN_DECAYS * tau * fs))
    t = np.arange(length) / fs
    kernel = np.exp(-t / tau) * np.sin(TWO_PI * f * t + rng.uniform(0, TWO_PI))
    out = np.zeros(n + length)
    # One slice a pass, in order: each sample sums its impacts as np.add.at would.
    for start, amplitude in zip(starts, peak * rng.uniform(0.7, 1.0, len(starts))):
        out[start:start + length] += amplitude * kernel
    return out[:n]


def band_noise(n: int, fs: float, rms: float, centre_hz: tuple[float, float],
               rng: np.random.Generator) -> np.ndarray:
    """(n,) Gaussian noise of the given RMS through a second-order Butterworth band-pass
    one octave either side of a centre drawn log-uniform in centre_hz (its top capped
    so that the band stays below 0.45 fs)."""
    low, high = centre_hz[0], min(centre_hz[1], 0.45 * fs / 2)
    if not 0 < low <= high:
        raise SignalError(f"process noise centred from {low:g} Hz: expected above 0 and at "
                          f"most {0.45 * fs / 2:g} Hz at fs = {fs:g} Hz")
    centre = _loguniform(rng, low, high)
    sos = signal.butter(2, (centre / 2, centre * 2), "bandpass", fs=fs, output="sos")
    x = signal.sosfilt(sos, rng.standard_normal(n))
    power = float(np.mean(np.square(x)))
    return x * (rms / math.sqrt(power)) if power > 0 else x


def healthy_sources(hp_angle_rad: np.ndarray, fs: float, rms: np.ndarray,
                    spec: HealthySpec, rngs: list[np.random.Generator]
                    ) -> tuple[np.ndarray, np.ndarray]:
    """What HealthySpec adds, for c channels, channel i drawn from rngs[i]: the factor
    (c, n) each channel's response is multiplied by, and the sum (c, n) added to it.
    hp_angle_rad (n,): the HP shaft's angle at each sample (rad); rms (c,): each
    channel's reference for the relative amplitudes."""
    fs = check_rate(fs)
    hp = np.asarray(hp_angle_rad, dtype=float)
    n, c = hp.shape[-1], len(rngs)
    factor, added = np.ones((c, n)), np.zeros((c, n))
    for i, g in enumerate(rngs):
        k = spec.modulation_harmonics
        if spec.modulation_depth > 0 and k:
            depth = spec.modulation_depth * g.uniform(0, 1, k) / np.arange(1, k + 1)
            factor[i] += harmonics(hp, 1, depth, g.uniform(0, TWO_PI, k), fs)
        if spec.looseness_rel > 0:
            added[i] += periodic_impacts(hp, 1.0, fs, spec.looseness_rel * rms[i],
                                         spec.impulse_hz, spec.impulse_decay_ms,
                                         spec.looseness_jitter, g)
        if spec.process_noise_rel > 0:
            added[i] += band_noise(n, fs, spec.process_noise_rel * rms[i],
                                   spec.process_noise_hz, g)
        if spec.distractor_order > 0:
            if spec.distractor_rel > 0:
                added[i] += periodic_impacts(hp, spec.distractor_order, fs,
                                             spec.distractor_rel * rms[i], spec.impulse_hz,
                                             spec.impulse_decay_ms, 0.0, g)
            if spec.distractor_modulation > 0:
                factor[i] += spec.distractor_modulation * np.cos(
                    spec.distractor_order * hp + g.uniform(0, TWO_PI))
    return factor, added
