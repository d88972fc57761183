"""The measurement chain and the interference of a simulated run (datagen.physics.measurement,
docs/model.md §10.4): where they put their lines, how they are seeded per channel."""
from dataclasses import replace
import math

import numpy as np
import pytest

from scipy.signal import welch

from datagen import simulate
from datagen.dsp import amplitude_spectrum
from datagen.physics.interference import interference
from datagen.physics.measurement import chains, interfered, interference_spec, sensed
from datagen.config import load_config
from datagen.physics.model import CHANNELS
from datagen.physics.simulation import simulate as run_scenario

SHORT = {"simulation.duration_s": 0.5}


def test_each_channel_rings_at_its_own_drawn_resonance():
    """One resonance per channel, drawn in 3-9 kHz with Q 10 and A 30: the measured
    record's spectrum over the clean one peaks at the frequency drawn for that channel,
    1 + A high; the truth (lines, speeds) is unchanged."""
    overrides = {**SHORT, "measurement.resonances": 1, "measurement.resonance_low_hz": 3000.0,
                 "measurement.resonance_high_hz": 9000.0, "measurement.q_low": 10.0,
                 "measurement.q_high": 10.0, "measurement.amplification_low": 30.0,
                 "measurement.amplification_high": 30.0, "measurement.seed": 3}
    clean, measured = simulate(overrides=SHORT), simulate(overrides=overrides)
    drawn = chains(load_config(overrides=overrides).measurement, 25600.0)
    fs = clean.metadata["fs"]
    for name in CHANNELS:
        f, p_clean = welch(clean.channels[name], fs, nperseg=1024)
        _, p_measured = welch(measured.channels[name], fs, nperseg=1024)
        gain = np.sqrt(p_measured / p_clean)
        f_i = drawn[name].resonance_hz[0]
        assert abs(f[np.argmax(gain)] - f_i) <= 2 * f[1], name
        assert gain.max() == pytest.approx(31.0, rel=0.15)
    assert len({round(c.resonance_hz[0]) for c in drawn.values()}) == len(CHANNELS)
    truth = ("hp_speed_hz", "bpfi_hz", "bpfi_eff_hz", "tacho_hz", "fault_type")
    assert {k: clean.metadata[k] for k in truth} == {k: measured.metadata[k] for k in truth}


def test_each_channel_draws_its_own_chain_from_the_seed():
    cfg = load_config(overrides={"measurement.resonances": 2, "measurement.highpass_low_hz": 1.0,
                                 "measurement.highpass_high_hz": 20.0,
                                 "measurement.gain_low_db": -6.0, "measurement.gain_high_db": 6.0,
                                 "measurement.seed": 11})
    drawn = chains(cfg.measurement, 25600.0)
    assert list(drawn) == list(CHANNELS)
    assert len({c.resonance_hz for c in drawn.values()}) == len(CHANNELS)
    for chain in drawn.values():
        assert all(1500.0 <= f <= 0.4 * 25600.0 for f in chain.resonance_hz)
        assert 1.0 <= chain.highpass_hz <= 20.0 and -6.0 <= chain.gain_db <= 6.0
    assert chains(cfg.measurement, 25600.0) == drawn
    other = chains(load_config(overrides={"measurement.resonances": 2,
                                          "measurement.seed": 12}).measurement, 25600.0)
    assert other["acc_bR1_x"] != drawn["acc_bR1_x"]
    assert chains(load_config().measurement, 25600.0) is None


def test_interference_is_added_to_each_channel_from_its_own_generator():
    """What a run with interference adds to the same run without it is, channel by
    channel, the generator's signal drawn from SeedSequence(seed, spawn_key=(i,)) at the
    measured channel's RMS: tones at k f_HP, k f_LP, N f_LP +- f_LP and 50 Hz."""
    overrides = {**SHORT, "interference.shaft_harmonics": 3, "interference.shaft_rel": 0.3,
                 "interference.mesh_teeth": 31, "interference.mesh_rel": 0.5,
                 "interference.mesh_sideband_rel": 0.4, "interference.line_hz": 50.0,
                 "interference.line_harmonics": 2, "interference.line_rel": 0.2,
                 "interference.seed": 8}
    cfg = load_config(overrides=overrides)
    clean, noisy = simulate(overrides=SHORT), simulate(cfg)
    fs = clean.metadata["fs"]
    t = (round(0.2 * fs) + np.arange(len(clean.t))) / fs
    angles = np.stack([2 * math.pi * 30.0 * t, 2 * math.pi * 20.0 * t])
    for i, name in enumerate(CHANNELS):
        x = clean.channels[name]
        rms = math.sqrt(np.mean(np.square(x)))
        rng = np.random.default_rng(np.random.SeedSequence(8, spawn_key=(i,)))
        expected = interference(angles, fs, [rms], interference_spec(cfg.interference),
                                [rng])[0]
        np.testing.assert_allclose(noisy.channels[name] - x, expected, atol=1e-9 * rms)
    freqs, amp = amplitude_spectrum(noisy.channels["acc_c_y"] - clean.channels["acc_c_y"], fs)
    lines = [30.0, 60.0, 90.0, 20.0, 40.0, 60.0, 620.0, 600.0, 640.0, 50.0, 100.0]
    for f0 in lines:
        assert amp[np.argmin(np.abs(freqs - f0))] > 100 * np.median(amp), f0


def test_with_the_tables_at_their_defaults_the_channels_are_untouched():
    cfg = load_config(overrides=SHORT)
    channels = {name: np.ones(8) for name in CHANNELS}
    assert sensed(cfg.measurement, cfg.simulation.fs_hz, channels) is channels
    assert interfered(cfg.interference, cfg.simulation.fs_hz, channels, [1.0] * len(channels),
                      lambda: np.zeros((2, 8))) is channels


def test_interference_relative_to_the_healthy_machine_is_the_healthy_twins():
    """interference.reference = "healthy": a faulty run's interference is that of the same
    run without its defect (its tones and noise stand at the healthy machine's RMS, not
    at a level the defect raised), so the record minus its clean self equals the twin's;
    with "record" (the default) it grows with the defect; given or simulated, the
    healthy RMS is the same."""
    tones = {**SHORT, "interference.shaft_harmonics": 3, "interference.shaft_rel": 0.5,
             "interference.process_noise_rel": 0.3, "interference.seed": 5}
    fault = {"fault.type": "inner", "fault.width_mm": 1.0}

    def added(overrides):
        measured = simulate(overrides={**overrides, **tones}).channels
        clean = simulate(overrides={**overrides, **SHORT}).channels
        return {name: measured[name] - clean[name] for name in CHANNELS}

    healthy = added({"fault.type": "normal"})
    for reference, same in (("healthy", True), ("record", False)):
        faulty = added({**fault, "interference.reference": reference})
        gaps = [np.std(faulty[n] - healthy[n]) / np.std(healthy[n]) for n in CHANNELS]
        assert (max(gaps) < 1e-9) if same else (max(gaps) > 0.05), (reference, gaps)
    scenario = load_config(overrides={**fault, **tones, "interference.reference": "healthy"})
    twin = run_scenario(scenario.replace(fault=replace(scenario.fault, type="normal")))
    given = run_scenario(scenario, reference_rms=twin.sensed_rms)
    for name in CHANNELS:
        np.testing.assert_array_equal(given.channels[name], run_scenario(scenario).channels[name])
