"""The DSP primitives (datagen.dsp): the fast kurtogram's structure and spectral-kurtosis
sanity, and every function on stacks of signals along any axis."""
import numpy as np
import pytest

from datagen.dsp import (SignalError, amplitude_spectrum, bandpass, default_levels,
                         demodulation_band, envelope_spectrum, fast_kurtogram, squared_envelope)

FS = 12000.0


def noise(seed, n=24000):
    return np.random.default_rng(seed).standard_normal(n)


def bursts(n=24000, centre_hz=4500.0, every=3000, length=120, gain=3.0):
    """Hann-shaped tone bursts at centre_hz, one each ``every`` samples. (n,)"""
    x = np.zeros(n)
    m = np.arange(length)
    burst = gain * np.hanning(length) * np.sin(2 * np.pi * centre_hz * m / FS)
    for start in range(0, n - length, every):
        x[start:start + length] += burst
    return x


def test_structure():
    k = fast_kurtogram(noise(0), FS, n_levels=5)
    np.testing.assert_allclose(k.levels, [0, 1, np.log2(3), 2, 1 + np.log2(3), 3,
                                          2 + np.log2(3), 4, 3 + np.log2(3), 5])
    np.testing.assert_array_equal(k.n_bands, [1, 2, 3, 4, 6, 8, 12, 16, 24, 32])
    assert k.kurtosis.shape == (10, 3 * 2**5)
    np.testing.assert_allclose(k.bandwidth_hz, FS / 2 / k.n_bands)
    assert k.column_hz[0] == pytest.approx(FS / 2 / 96 / 2)
    # each band's value is repeated over the columns it covers
    assert np.all(k.kurtosis[1, :48] == k.kurtosis[1, 0])
    assert k.best_kurtosis == k.kurtosis.max()


def test_default_depth_keeps_128_samples_per_band():
    assert default_levels(2048) == 4
    assert default_levels(120000) == 9
    assert fast_kurtogram(noise(0, 2048), FS).kurtosis.shape[0] == 8


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_gaussian_noise_is_near_zero(seed):
    k = fast_kurtogram(noise(seed), FS)
    assert abs(k.kurtosis[0, 0]) < 0.1  # the full band
    assert k.best_kurtosis < 2.0  # the largest of ~400 estimates from ~140 samples each
    assert abs(np.median(k.kurtosis)) < 0.1


def test_impulses_raise_it_in_their_band():
    x = noise(3) + bursts()
    k = fast_kurtogram(x, FS)
    assert k.best_kurtosis > 5
    low, high = k.best_band_hz
    assert low <= 4500.0 <= high
    assert k.best_kurtosis > 3 * fast_kurtogram(noise(3), FS).best_kurtosis


def test_a_strong_tone_is_not_impulsive():
    # A tone whose record holds no whole number of periods: the record's ends must
    # not look like transients in the bands near it.
    t = np.arange(24000) / FS
    x = 10 * np.sin(2 * np.pi * 29.93 * t + 0.3) + noise(4)
    assert fast_kurtogram(x, FS).best_kurtosis < 2.0


def test_a_pure_tone_has_kurtosis_minus_one():
    t = np.arange(24000) / FS
    k = fast_kurtogram(np.sin(2 * np.pi * 1000.0 * t), FS, n_levels=3)
    assert k.kurtosis[0, 0] == pytest.approx(-1.0, abs=0.01)


def test_min_bandwidth_restricts_the_best_band():
    x = noise(5) + bursts(centre_hz=2000.0)
    k = fast_kurtogram(x, FS, min_bandwidth_hz=1000.0)
    assert k.best_bandwidth_hz >= 1000.0
    low, high = k.best_band_hz
    assert low <= 2000.0 <= high


def test_min_low_edge_keeps_the_band_above_it():
    """Bursts at 600 Hz are the most impulsive thing in the record; with the band's
    lower edge held at 1500 Hz or above, the weaker bursts at 4500 Hz win instead."""
    x = noise(6) + bursts(centre_hz=600.0, gain=6.0) + bursts(centre_hz=4500.0, every=2400)
    low, high = fast_kurtogram(x, FS).best_band_hz
    assert low <= 600.0 <= high
    k = fast_kurtogram(x, FS, min_low_hz=1500.0)
    low, high = k.best_band_hz
    assert low >= 1500.0 and low <= 4500.0 <= high


@pytest.mark.parametrize("kwargs, x", [
    ({"n_levels": 0}, noise(0)),
    ({"min_low_hz": -1.0}, noise(0)),
    ({"min_bandwidth_hz": 2000.0, "min_low_hz": 4500.0}, noise(0)),
    ({"n_levels": 12}, noise(0)),
    ({"n_levels": 2.5}, noise(0)),
    ({"min_bandwidth_hz": FS}, noise(0)),
    ({}, np.ones((3, 30))),
    ({}, np.ones(100) * 1j),
    ({}, np.r_[noise(0), np.inf]),
])
def test_bad_input_raises_signal_error(kwargs, x):
    with pytest.raises(SignalError):
        fast_kurtogram(x, FS, **kwargs)


def test_bad_rate_raises_signal_error():
    with pytest.raises(SignalError, match="fs"):
        fast_kurtogram(noise(0), 0.0)


def test_a_stack_of_signals_gets_each_its_own_kurtogram_bit_for_bit():
    stack = np.stack([noise(1) + bursts(centre_hz=1500.0), noise(2) + bursts(centre_hz=4500.0),
                      noise(3)])
    together = fast_kurtogram(stack, FS, min_bandwidth_hz=500.0)
    assert together.kurtosis.shape[0] == 3 and together.best_center_hz.shape == (3,)
    lows, highs = together.best_band_hz
    for i, x in enumerate(stack):
        alone = fast_kurtogram(x, FS, min_bandwidth_hz=500.0)
        np.testing.assert_array_equal(together.kurtosis[i], alone.kurtosis)
        assert (lows[i], highs[i]) == alone.best_band_hz
    assert lows[0] <= 1500.0 <= highs[0] and lows[1] <= 4500.0 <= highs[1]
    by_columns = fast_kurtogram(stack.T, FS, min_bandwidth_hz=500.0, axis=0)
    np.testing.assert_array_equal(by_columns.kurtosis, together.kurtosis)
    deeper = fast_kurtogram(stack.reshape(3, 1, -1), FS, min_bandwidth_hz=500.0)
    assert deeper.best_center_hz.shape == (3, 1)
    np.testing.assert_array_equal(demodulation_band(stack, FS, 500.0)[0],
                                  [demodulation_band(x, FS, 500.0)[0] for x in stack])


def test_filters_and_spectra_work_along_any_axis_as_on_each_signal():
    stack = np.stack([noise(4, 4096), bursts(4096), noise(5, 4096)])
    band = (1000.0, 5000.0)
    for name, function in (("bandpass", lambda x, **kw: bandpass(x, FS, *band, **kw)),
                           ("squared_envelope", lambda x, **kw: squared_envelope(x, FS, band, **kw)),
                           ("amplitude", lambda x, **kw: amplitude_spectrum(x, FS, **kw)[1]),
                           ("envelope", lambda x, **kw: envelope_spectrum(x, FS, band, **kw)[1])):
        together = function(stack)
        for i, x in enumerate(stack):
            np.testing.assert_array_equal(together[i], function(x), err_msg=name)
        np.testing.assert_array_equal(function(stack.T, axis=0), together.T, err_msg=name)
    with pytest.raises(SignalError, match="band"):
        bandpass(stack, FS, 5000.0, 1000.0)
