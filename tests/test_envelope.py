"""Envelope analysis on a synthetic inner-race fault signal
(diagnostics.representations.envelope_lines)."""
import numpy as np
import pytest

from datagen.dsp import SignalError, bandpass, demodulation_band, fast_kurtogram
from diagnostics.representations.envelope_lines import (DEFAULT_THRESHOLD_DB, detect_bpfi,
                                                        detect_line, envelope_order_features,
                                                        squared_envelope_spectrum)

FS = 25600.0
FAULT_HZ = 147.46
SHAFT_HZ = 30.0
RESONANCE_HZ = 3000.0
BIN_HZ = 1.0  # 1 s records


def bearing_signal(seed=0, impulses=True, fault_hz=FAULT_HZ, shaft_hz=SHAFT_HZ,
                   fault_rms=1.0, duration_s=1.0):
    """Impulses at fault_hz, amplitude-modulated at shaft_hz (depth 0.5), ringing a
    resonance at 3 kHz (damping ratio 0.03), plus unit white noise; without
    impulses, the noise and a shaft-rate sine. (n,) at FS."""
    rng = np.random.default_rng(seed)
    n = int(duration_s * FS)
    t = np.arange(n) / FS
    x = rng.standard_normal(n)
    if not impulses:
        return x + 2.0 * np.sin(2 * np.pi * shaft_hz * t)
    train = np.zeros(n)
    hits = np.round(np.arange(0, duration_s, 1 / fault_hz) * FS).astype(int)
    train[hits] = 1 + 0.5 * np.cos(2 * np.pi * shaft_hz * t[hits])
    wn, zeta = 2 * np.pi * RESONANCE_HZ, 0.03
    tau = np.arange(int(0.01 * FS)) / FS
    ringing = np.exp(-zeta * wn * tau) * np.sin(wn * np.sqrt(1 - zeta**2) * tau)
    fault = np.convolve(train, ringing)[:n]
    return x + fault_rms * fault / fault.std()


def test_kurtogram_best_band_holds_the_resonance():
    low, high = fast_kurtogram(bearing_signal(), FS).best_band_hz
    assert low <= RESONANCE_HZ <= high
    assert high - low < FS / 4  # a band, not the whole spectrum


def test_envelope_spectrum_peaks_at_the_fault_frequency():
    freqs, amplitude = squared_envelope_spectrum(bearing_signal(), FS)
    assert freqs.shape == amplitude.shape == (int(FS) // 2 + 1,)
    assert freqs[1] - freqs[0] == pytest.approx(BIN_HZ)
    above = freqs > 20
    assert abs(freqs[above][np.argmax(amplitude[above])] - FAULT_HZ) <= BIN_HZ


def test_detect_bpfi_finds_the_fault_its_sidebands_and_harmonic():
    result = detect_bpfi(bearing_signal(), FS, FAULT_HZ, SHAFT_HZ)
    assert result.detected
    assert result.score_db >= DEFAULT_THRESHOLD_DB
    assert abs(result.error_hz) <= result.bin_hz == pytest.approx(BIN_HZ)
    assert result.estimated_fault_hz == pytest.approx(FAULT_HZ + result.error_hz)
    lower, upper = result.sidebands
    assert lower.found and upper.found
    assert abs(lower.estimated_hz - (FAULT_HZ - SHAFT_HZ)) <= BIN_HZ
    assert abs(upper.estimated_hz - (FAULT_HZ + SHAFT_HZ)) <= BIN_HZ
    assert result.harmonics and result.harmonics[0].found
    assert abs(result.harmonics[0].estimated_hz - 2 * FAULT_HZ) <= 2 * BIN_HZ
    low, high = result.band_hz
    assert high - low >= 3 * (FAULT_HZ + SHAFT_HZ)


def test_the_demodulation_band_starts_above_the_lines_it_carries():
    x = bearing_signal()
    width = 3 * (FAULT_HZ + SHAFT_HZ)
    low, high = demodulation_band(x, FS, width)
    assert low >= width and high - low >= width
    assert detect_bpfi(x, FS, FAULT_HZ, SHAFT_HZ).band_hz == (low, high)
    low, high = demodulation_band(x, FS, 0.3 * FS)     # no room above: from 0 Hz
    assert low == 0.0 and high - low >= 0.3 * FS


def test_a_foreign_line_within_the_tolerance_does_not_take_the_estimate():
    """A line 2.46 Hz below BPFI (inside the 2 % tolerance) that is stronger than the
    fault's own line but has no shaft sidebands nor harmonic: the estimate stays on
    BPFI, where the comb is, and the score is the fault line's."""
    t = np.arange(int(FS)) / FS
    foreign_hz = 145.0
    carrier = np.sqrt(1 + 0.9 * np.cos(2 * np.pi * foreign_hz * t)) * np.cos(2 * np.pi * 5000 * t)
    x = bearing_signal(fault_rms=0.6) + 1.5 * carrier
    band = (2000.0, 6000.0)
    freqs, spectrum = squared_envelope_spectrum(x, FS, band)
    largest = detect_line(freqs, spectrum, FAULT_HZ, 0.02 * FAULT_HZ)
    assert abs(largest.peak_hz - foreign_hz) <= BIN_HZ      # the plain largest peak is foreign
    result = detect_bpfi(x, FS, FAULT_HZ, SHAFT_HZ, band=band)
    assert abs(result.error_hz) <= BIN_HZ
    assert result.detected and result.fundamental.amplitude < largest.amplitude


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_no_impulses_no_detection(seed):
    result = detect_bpfi(bearing_signal(seed, impulses=False), FS, FAULT_HZ, SHAFT_HZ)
    assert not result.detected
    assert result.score_db < DEFAULT_THRESHOLD_DB


def test_threshold_decides():
    x = bearing_signal()
    score = detect_bpfi(x, FS, FAULT_HZ, SHAFT_HZ).score_db
    assert not detect_bpfi(x, FS, FAULT_HZ, SHAFT_HZ, threshold_db=score + 1).detected
    assert detect_bpfi(x, FS, FAULT_HZ, SHAFT_HZ, threshold_db=score - 1).detected


def test_wrong_expected_frequency_is_not_found():
    # 1.3 x the fault frequency is no harmonic nor sideband of it.
    assert not detect_bpfi(bearing_signal(), FS, 1.3 * FAULT_HZ, SHAFT_HZ).detected


def test_envelope_spectrum_scaling():
    # (1 + m cos 2 pi fm t) cos 2 pi fc t: squared envelope 1 + 2m cos(.) + m^2 cos^2(.),
    # a line of amplitude 2m at fm and m^2/2 at 2 fm.
    t = np.arange(int(FS)) / FS
    m, fm, fc = 0.3, 50.0, 4000.0
    x = (1 + m * np.cos(2 * np.pi * fm * t)) * np.cos(2 * np.pi * fc * t)
    freqs, amplitude = squared_envelope_spectrum(x, FS, band=(3000.0, 5000.0))
    assert amplitude[freqs == fm][0] == pytest.approx(2 * m, rel=0.02)
    assert amplitude[freqs == 2 * fm][0] == pytest.approx(m**2 / 2, rel=0.05)
    assert amplitude[(freqs > 5) & (np.abs(freqs - fm) > 3) & (np.abs(freqs - 2 * fm) > 3)].max() \
        < 0.01 * m


def test_bandpass_keeps_the_band_and_rejects_the_rest():
    t = np.arange(int(FS)) / FS
    inside, outside = np.sin(2 * np.pi * 3000 * t), np.sin(2 * np.pi * 8000 * t)
    y = bandpass(inside + outside, FS, 2500.0, 3500.0)
    core = slice(2000, -2000)
    assert np.allclose(y[core], inside[core], atol=0.02)
    assert np.allclose(bandpass(outside, FS, 0.0, 4000.0)[core], 0, atol=0.01)
    assert np.allclose(bandpass(inside, FS, 5000.0, FS / 2)[core], 0, atol=0.01)
    assert np.array_equal(bandpass(inside, FS, 0.0, FS / 2), inside)


def test_detect_line_refines_the_frequency():
    fs, n, f0 = 1000.0, 1000, 100.3
    rng = np.random.default_rng(4)
    t = np.arange(n) / fs
    x = np.sin(2 * np.pi * f0 * t) + 0.01 * rng.standard_normal(n)
    window = np.hanning(n)
    spectrum = np.abs(np.fft.rfft(x * window))
    freqs = np.fft.rfftfreq(n, 1 / fs)
    line = detect_line(freqs, spectrum, 101.0, 2.0)
    assert line.found and line.peak_hz == 100.0
    assert abs(line.estimated_hz - f0) < 0.1
    assert line.prominence_db > 30
    assert not detect_line(freqs, spectrum, 300.0, 2.0).found


def test_order_features_carry_across_speeds():
    order = FAULT_HZ / SHAFT_HZ
    orders = [1.0, order, 2 * order, 1.3 * order]
    for shaft_hz in (SHAFT_HZ, 40.0):
        x = bearing_signal(seed=5, fault_hz=order * shaft_hz, shaft_hz=shaft_hz)
        features = envelope_order_features(x, FS, shaft_hz, orders=orders)
        assert features.shape == (4,)
        assert features[1] > 10 and features[2] > 10
        assert features[1] > 5 * features[3]
    healthy = envelope_order_features(bearing_signal(6, impulses=False), FS, SHAFT_HZ, orders)
    assert healthy[1] < 5


@pytest.mark.parametrize("call", [
    lambda: detect_bpfi(np.zeros((2, 100)), FS, FAULT_HZ, SHAFT_HZ),
    lambda: detect_bpfi(np.full(1000, np.nan), FS, FAULT_HZ, SHAFT_HZ),
    lambda: detect_bpfi(np.ones(1000), -1.0, FAULT_HZ, SHAFT_HZ),
    lambda: detect_bpfi(np.ones(1000), FS, -5.0, SHAFT_HZ),
    lambda: detect_bpfi(np.ones(1000), FS, FS, SHAFT_HZ),
    lambda: detect_bpfi(np.ones(1000), FS, FAULT_HZ, 2 * FAULT_HZ),
    lambda: bandpass(np.ones(1000), FS, 500.0, 100.0),
    lambda: squared_envelope_spectrum(np.ones(1000), FS, band=(0.0, FS)),
    lambda: squared_envelope_spectrum(np.ones(1000), FS, band="wide"),
    lambda: detect_line(np.arange(10.0), np.ones(10), 50.0, 1.0),
    lambda: envelope_order_features(np.ones(1000), FS, SHAFT_HZ, orders=[]),
])
def test_bad_input_raises_signal_error(call):
    with pytest.raises(SignalError):
        call()


def test_order_features_of_a_stack_are_those_of_each_signal():
    from diagnostics.representations.envelope_lines import envelope_order_features_stack
    signals = np.stack([bearing_signal(seed) for seed in (1, 2, 3)])
    shafts, orders = [30.0, 31.0, 29.0], [[4.9154, 3.0846], [4.9154, 2.0705, 1.0], [1.0]]
    stacked = envelope_order_features_stack(signals, FS, shafts, orders)
    for x, shaft, these, got in zip(signals, shafts, orders, stacked):
        np.testing.assert_array_equal(got, envelope_order_features(x, FS, shaft, these))
    with pytest.raises(SignalError, match="expected one each"):
        envelope_order_features_stack(signals, FS, shafts[:2], orders)
