"""The DSP of machine variability: the measurement chain, interference and order
tracking from a tachometer (datagen.dsp.measurement, .interference, .angular)."""
import math

import numpy as np
import pytest
from scipy.signal import welch

from datagen.dsp import SignalError, amplitude_spectrum, fast_kurtogram
from datagen.dsp.angular import order_track, shaft_revolutions
from datagen.physics.interference import InterferenceSpec, harmonics, impulses, interference
from datagen.dsp.measurement import Chain, ChainRanges, apply_chain, draw_chain

FS = 25600.0


def test_a_resonance_of_the_chain_peaks_at_its_frequency_with_its_amplification():
    """White noise through one resonance: the gain at f_i is 1 + A_i (the band-pass has
    unit peak gain there), and its half-power width is about f_i / Q_i."""
    x = np.random.default_rng(0).standard_normal(1 << 18)
    chain = Chain(resonance_hz=(6000.0,), q=(20.0,), amplification=(9.0,), highpass_hz=0.0,
                  gain_db=0.0)
    f, p_in = welch(x, FS, nperseg=4096)
    _, p_out = welch(apply_chain(x, FS, chain), FS, nperseg=4096)
    gain = p_out / p_in
    peak = f[np.argmax(gain)]
    assert abs(peak - 6000.0) <= f[1]
    assert np.sqrt(gain.max()) == pytest.approx(10.0, rel=0.1)
    # Away from the resonance the chain passes the signal unchanged.
    assert np.sqrt(np.median(gain[(f > 500) & (f < 2000)])) == pytest.approx(1.0, abs=0.05)
    half_power = f[gain - 1 > (gain.max() - 1) / 2]
    assert half_power.max() - half_power.min() == pytest.approx(6000.0 / 20.0, rel=0.3)


@pytest.mark.parametrize("f_i", [3000.0, 6000.0, 9000.0])
def test_a_resonance_moves_the_kurtogram_band_to_it(f_i):
    """Impacts at random times in white noise: flat spectra, so no band stands out. A
    mount resonance raises the impacts above the noise in its band only (the noise
    enters after the sensor), and the fast kurtogram's best band moves there."""
    rng = np.random.default_rng(4)
    n = 1 << 15
    impacts = np.zeros(n)
    impacts[rng.choice(n, 40, replace=False)] = 1.0
    chain = Chain((f_i,), (10.0,), (30.0,), highpass_hz=0.0, gain_db=0.0)
    noise = 3.0 * np.std(apply_chain(impacts, FS, chain)) * rng.standard_normal(n)
    low, high = fast_kurtogram(apply_chain(impacts, FS, chain) + noise, FS,
                               min_bandwidth_hz=400.0).best_band_hz
    assert low <= f_i <= high
    plain = fast_kurtogram(impacts + noise, FS, min_bandwidth_hz=400.0)
    assert plain.best_kurtosis < 0.5 * fast_kurtogram(apply_chain(impacts, FS, chain) + noise,
                                                      FS, min_bandwidth_hz=400.0).best_kurtosis


def test_the_highpass_and_gain_follow_their_first_order_response():
    t = np.arange(1 << 17) / FS
    chain = Chain((), (), (), highpass_hz=10.0, gain_db=6.0)
    g = 10 ** (6.0 / 20)
    for f_hz, expected in ((1000.0, g), (5.0, g * 0.5 / math.sqrt(1 + 0.25))):
        x = np.sin(2 * math.pi * f_hz * t)
        y = apply_chain(x, FS, chain)
        steady = slice(len(t) // 2, None)        # after the high-pass's transient
        assert np.std(y[steady]) / np.std(x[steady]) == pytest.approx(expected, rel=0.02)


def test_chains_are_drawn_within_their_ranges_from_the_generator():
    ranges = ChainRanges(resonances=2, resonance_hz=(2000.0, 50000.0), q=(5.0, 40.0),
                         amplification=(1.0, 30.0), highpass_hz=(1.0, 20.0), gain_db=(-6.0, 6.0))
    drawn = [draw_chain(np.random.default_rng(seed), FS, ranges) for seed in range(50)]
    for chain in drawn:
        assert len(chain.resonance_hz) == 2
        assert all(2000.0 <= f <= 0.4 * FS for f in chain.resonance_hz)   # capped at 0.4 fs
        assert all(5.0 <= q <= 40.0 for q in chain.q)
        assert 1.0 <= chain.highpass_hz <= 20.0 and -6.0 <= chain.gain_db <= 6.0
    assert draw_chain(np.random.default_rng(3), FS, ranges) == drawn[3]
    assert len({c.resonance_hz for c in drawn}) == 50
    assert set(drawn[0].as_dict()) == {"resonance1_hz", "q1", "amplification1", "resonance2_hz",
                                       "q2", "amplification2", "highpass_hz", "gain_db"}
    with pytest.raises(SignalError, match="resonance_hz from 20000 Hz"):
        draw_chain(np.random.default_rng(0), FS, ChainRanges(resonance_hz=(20000.0, 30000.0)))
    with pytest.raises(SignalError, match="q range"):
        draw_chain(np.random.default_rng(0), FS, ChainRanges(q=(40.0, 5.0)))


def _peak_near(freqs, amp, f0):
    near = np.abs(freqs - f0) <= 1.5 * freqs[1]
    return amp[near].max()


def test_harmonics_are_the_sum_of_their_cosines_and_drop_what_would_alias():
    rng = np.random.default_rng(7)
    angle = np.cumsum(rng.uniform(0.01, 0.02, 4096))       # a varying speed
    amplitudes, phases = rng.uniform(0, 1, 5), rng.uniform(0, 2 * math.pi, 5)
    expected = sum(a * np.cos((3 + j) * angle + p) for j, (a, p) in enumerate(zip(amplitudes, phases)))
    np.testing.assert_allclose(harmonics(angle, 3, amplitudes, phases, FS), expected, atol=1e-12)
    # Forty times faster (0.6 rad per sample): orders 6 and 7 pass pi rad per sample,
    # half the sampling rate, and are left out; 3, 4 and 5 stay.
    fast = angle * 40
    kept = sum(a * np.cos((3 + j) * fast + p) for j, (a, p) in enumerate(zip(amplitudes[:3],
                                                                             phases[:3])))
    np.testing.assert_allclose(harmonics(fast, 3, amplitudes, phases, FS), kept, atol=1e-10)


def test_interference_tones_sit_at_their_frequencies():
    """Shaft harmonics, a mesh tone N f_LP with sidebands f_LP either side, and the
    line frequency's harmonics, each where it belongs and nowhere else."""
    n, f_hp, f_lp = 51200, 30.0, 20.0             # 2 s: every tone on a bin
    t = np.arange(n) / FS
    angles = np.stack([2 * math.pi * f_hp * t, 2 * math.pi * f_lp * t])
    spec = InterferenceSpec(shaft_harmonics=3, shaft_rel=1.0, mesh_teeth=37, mesh_rel=2.0,
                            mesh_sideband_rel=0.5, line_hz=50.0, line_harmonics=2, line_rel=1.0)
    x = interference(angles, FS, [1.0], spec, [np.random.default_rng(1)])[0]
    freqs, amp = amplitude_spectrum(x, FS)
    expected = {k * f_hp for k in (1, 2, 3)} | {k * f_lp for k in (1, 2, 3)} | {
        37 * f_lp, 36 * f_lp, 38 * f_lp, 50.0, 100.0}
    floor = np.median(amp)
    for f0 in expected:
        assert _peak_near(freqs, amp, f0) > 1000 * floor, f0
    assert _peak_near(freqs, amp, 37 * f_lp) == pytest.approx(2.0, rel=0.05)
    assert _peak_near(freqs, amp, 36 * f_lp) == pytest.approx(1.0, rel=0.05)
    lines = np.zeros(len(freqs), bool)
    for f0 in expected:
        lines |= np.abs(freqs - f0) <= 3 * freqs[1]
    assert amp[~lines].max() < 1e-3 * amp.max()


def test_shaft_tones_follow_a_varying_speed():
    """The tones take the shaft's angle: under a ramp the k-th tone's phase is k times
    the shaft's, so it sits at order k exactly."""
    n = 1 << 16
    speed = np.linspace(20.0, 40.0, n)
    revs = shaft_revolutions(speed, FS)
    angles = np.stack([2 * math.pi * revs, 2 * math.pi * revs / 1.5])
    x = interference(angles, FS, [1.0], InterferenceSpec(shaft_harmonics=2, shaft_rel=1.0),
                     [np.random.default_rng(2)])[0]
    tracked = order_track(x, FS, speed, samples_per_rev=64)
    orders, amp = amplitude_spectrum(tracked, 64.0)
    for order in (1, 2, 1 / 1.5, 2 / 1.5):
        assert _peak_near(orders, amp, order) > 100 * np.median(amp)


def test_impulses_arrive_at_the_poisson_rate_and_ring_in_their_band():
    n = int(40 * FS)
    rng = np.random.default_rng(5)
    x = impulses(n, FS, 10.0, 1.0, (3000.0, 4000.0), (1.0, 2.0), rng)
    onsets = np.flatnonzero((np.abs(x[1:]) > 0) & (x[:-1] == 0))
    assert 400 * 0.8 < len(onsets) < 400 * 1.2             # 10 per second over 40 s
    f, p = welch(x, FS, nperseg=2048)
    assert 3000.0 <= f[np.argmax(p)] <= 4000.0
    assert np.abs(x).max() <= 1.0 * 1.5                    # peaks of 0.5-1, a few overlapping
    assert not impulses(n, FS, 0.0, 1.0, (3000.0, 4000.0), (1.0, 2.0), rng).any()


def test_order_tracking_turns_a_ramp_smeared_line_into_a_sharp_order():
    """A line at order 4.9 under a run-up from 20 to 40 Hz: smeared over 98-196 Hz in
    the plain spectrum, one bin wide in the order spectrum."""
    n = int(4 * FS)
    speed = np.linspace(20.0, 40.0, n)
    revs = shaft_revolutions(speed, FS)
    x = np.cos(2 * math.pi * 4.9 * revs)
    freqs, amp = amplitude_spectrum(x, FS)
    assert amp.max() < 0.2                                  # smeared: no line stands up
    tracked = order_track(x, FS, speed, samples_per_rev=128)
    orders, order_amp = amplitude_spectrum(tracked, 128.0)
    assert abs(orders[np.argmax(order_amp)] - 4.9) <= orders[1]
    assert order_amp.max() > 0.8
    assert len(tracked) == math.floor(revs[-1] * 128) + 1
    with pytest.raises(SignalError, match="positive speed"):
        order_track(x, FS, speed - 30.0, 128)
    with pytest.raises(SignalError, match="one speed per sample"):
        order_track(x[:-1], FS, speed, 128)
