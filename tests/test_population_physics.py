"""What a population of machines draws, against the physics it stands for
(docs/variability.md): the converter's rate with an anti-alias filter, static loads and
preloads, bearings from the catalog of real ones and scaled between them, what a
healthy machine adds (shaft modulation, looseness, process noise, a distractor), and the
converter's clipping and quantization."""
import math

import numpy as np
import pytest

from datagen import simulate
from datagen.config import load_config
from datagen.dsp import envelope_spectrum, resample
from datagen.physics.interference import HealthySpec, healthy_sources
from datagen.dsp.measurement import Chain, digitize
from datagen.physics.bearings import characteristic_frequencies
from datagen.physics.model import CHANNELS
from datagen.physics.scenario import STIFFNESS_SIZE_POWER
from datagen.physics.simulation import prepare

SHORT = {"simulation.duration_s": 0.2, "simulation.settle_s": 0.05, "fault.type": "normal"}


def test_an_oversampled_record_is_the_faster_one_through_an_anti_alias_filter():
    """At 12 kHz with the dynamics at 48 kHz the record is the 48 kHz record resampled
    to 12 kHz (the same steps; the filter settled at both ends, so its middle matches)."""
    fast = simulate(overrides={**SHORT, "fault.type": "inner", "simulation.fs_hz": 48000.0})
    slow = simulate(overrides={**SHORT, "fault.type": "inner", "simulation.fs_hz": 12000.0,
                               "simulation.oversample": 4})
    assert slow.metadata["fs"] == 12000.0 and slow.metadata["n_samples"] == 2400
    for name in ("acc_bR1_y", "acc_c_x"):
        expected = resample(fast.channels[name], 48000.0, 12000.0)
        middle = slice(200, 2200)
        np.testing.assert_allclose(slow.channels[name][middle], expected[middle],
                                   atol=1e-6 * np.abs(expected).max())


def test_min_internal_fs_picks_the_first_multiple_at_or_above_it():
    scenario = load_config(overrides={"simulation.fs_hz": 12000.0,
                                      "simulation.min_internal_fs_hz": 40000.0})
    assert scenario.simulation.internal_factor == 4
    assert scenario.simulation.internal_fs_hz == 48000.0
    assert load_config().simulation.internal_factor == 1


def _support_contacts(overrides: dict) -> np.ndarray:
    """Each ball's contact deflection (m) in the right support bearing at rest."""
    prep = prepare(load_config(overrides={**SHORT, **overrides}))
    q, model = prep.y0[:22], prep.model
    inner, outer = model.bear_idx[0]
    x = q[2 * inner] - q[2 * outer]
    y = q[2 * inner + 1] - q[2 * outer + 1]
    angles = np.arctan2(model.ball_sin[0], model.ball_cos[0])[:model.bearings[0].n_balls]
    return x * np.cos(angles) + y * np.sin(angles) - model.bear_coef[0, 1]


def test_a_preload_loads_every_ball_and_a_static_load_deflects_the_bearing_further():
    loose = _support_contacts({})
    preloaded = _support_contacts({"bearings.clearance_shift_um": -10.0})
    assert (loose > 0).sum() < len(loose)               # with clearance: a load zone
    assert (preloaded > 0).all()                        # preloaded: every ball carries
    heavy = _support_contacts({"loads.hp_static_load_n": 2000.0})
    assert heavy.max() > 1.5 * loose.max()


def test_a_scaled_bearing_keeps_its_lines_as_orders_and_stiffens_as_its_ball_grows():
    scenario = load_config(overrides={"bearings.support": "6205-2RS",
                                      "bearings.support_size_scale": 1.3})
    plain = load_config(overrides={"bearings.support": "6205-2RS"}).bearing("support")
    scaled = scenario.bearing("support")
    assert scaled.ball_m == pytest.approx(1.3 * plain.ball_m)
    assert scaled.pitch_m == pytest.approx(1.3 * plain.pitch_m)
    assert scaled.contact_stiffness == pytest.approx(plain.contact_stiffness
                                                     * 1.3 ** STIFFNESS_SIZE_POWER)
    for line in ("bpfi", "bpfo", "bsf", "ftf"):
        assert (characteristic_frequencies(scaled, 1.0, 0.0)[line]
                == pytest.approx(characteristic_frequencies(plain, 1.0, 0.0)[line]))


@pytest.mark.parametrize("name, published", [
    # The orders their sources publish (docs/variability.md): BPFI, BPFO, FTF, 2 x BSF.
    ("6205-2RS", {"bpfi": 5.4152, "bpfo": 3.5848, "ftf": 0.39828, "two_bsf": 4.7135}),
    ("6203-2RS", {"bpfi": 4.9469, "bpfo": 3.0530, "ftf": 0.3817, "two_bsf": 3.9874}),
    ("MB-ER-16K", {"bpfi": 5.428, "bpfo": 3.572}),
    ("MFS-MAFAULDA", {"bpfi": 5.002, "bpfo": 2.998, "ftf": 0.375, "two_bsf": 2 * 1.871}),
])
def test_the_catalogs_real_bearings_have_the_lines_their_sources_publish(name, published):
    catalog = load_config().catalog
    lines = characteristic_frequencies(catalog[name].bearing(name), 1.0, 0.0)
    lines["two_bsf"] = 2 * lines["bsf"]
    for line, value in published.items():
        assert lines[line] == pytest.approx(value, rel=2e-3), line


def test_the_catalog_holds_real_bearings_of_many_sizes():
    catalog = load_config().catalog
    balls = {name: entry.bearing(name).ball_m * 1e3 for name, entry in catalog.items()}
    assert len(catalog) >= 17
    assert min(balls.values()) < 3 and max(balls.values()) > 9
    assert len({entry.n_balls for entry in catalog.values()}) >= 4


def _envelope_line(x, fs, f0, band=(1000.0, 5000.0)):
    freqs, amp = envelope_spectrum(x, fs, band)
    near = np.abs(freqs - f0) <= 2 * freqs[1]
    floor = np.median(amp[(freqs > 5) & (freqs < 4 * f0)])
    return amp[near].max() / floor


def test_healthy_sources_put_their_lines_where_they_should():
    """Shaft modulation and looseness: envelope lines at the shaft order; a distractor:
    a line at its own order; process noise: more broadband energy."""
    fs, n, shaft_hz = 25600.0, 25600, 30.0
    hp = 2 * math.pi * shaft_hz * np.arange(n) / fs
    rng = np.random.default_rng(0)
    x = rng.standard_normal(n)                      # a broadband response to modulate
    rms = np.array([1.0])

    def run(**spec):
        factor, added = healthy_sources(hp, fs, rms, HealthySpec(impulse_hz=(2000.0, 4000.0),
                                                                 **spec),
                                        [np.random.default_rng(1)])
        return x * factor[0] + added[0]

    assert _envelope_line(run(modulation_depth=0.5, modulation_harmonics=1), fs, 30.0) > 8
    assert _envelope_line(run(looseness_rel=5.0), fs, 30.0) > 8
    distractor = run(distractor_order=3.37, distractor_rel=5.0)
    assert _envelope_line(distractor, fs, 3.37 * shaft_hz) > 8
    noisy = run(process_noise_rel=1.0)
    assert np.std(noisy) == pytest.approx(math.sqrt(2.0), rel=0.1)
    assert _envelope_line(x, fs, 30.0) < 5            # nothing without them


def test_a_distractor_lies_near_a_bearing_line_but_off_every_line():
    overrides = {**SHORT, "interference.distractor_rel": 1.0, "interference.seed": 4}
    scenario = load_config(overrides=overrides)
    from datagen.physics.simulation import run_distractor_order
    prep = prepare(scenario)
    order = run_distractor_order(scenario, prep.model)
    bearings = prep.model.machine_bearings()
    lines = [k * o for b in bearings for o in (b.bpfi_order, b.bpfo_order, b.bsf_order,
                                               2 * b.bsf_order, b.ftf_order) for k in (1, 2, 3)]
    assert order > 0 and min(abs(order / line - 1) for line in lines) >= 0.03
    near = [o for b in bearings for o in (b.bpfi_order, b.bpfo_order, 2 * b.bsf_order)]
    assert min(abs(order / line - 1) for line in near) <= 0.2


def test_the_converter_clips_at_its_full_scale_and_quantizes_to_its_bits():
    x = np.random.default_rng(3).standard_normal(10000)
    chain = Chain((), (), (), 0.0, 0.0, bits=8, clip_level=2.0)
    y = digitize(x, chain)
    full_scale = 2.0 * np.sqrt(np.mean(x ** 2))
    assert np.abs(y).max() <= full_scale + 1e-12
    steps = y / (2 * full_scale / 2 ** 8)
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-9)
    assert np.mean(np.abs(x) > full_scale) > 0.03     # some samples were clipped
    untouched = Chain((), (), (), 0.0, 0.0)
    np.testing.assert_array_equal(digitize(x, untouched), x)


def test_a_subset_of_channels_is_what_those_channels_are_among_all():
    overrides = {**SHORT, "measurement.resonances": 1, "measurement.seed": 5,
                 "interference.shaft_harmonics": 3, "interference.shaft_rel": 0.2,
                 "interference.looseness_rel": 1.0, "interference.seed": 6}
    everything = simulate(overrides=overrides)
    from datagen.physics.simulation import simulate as simulate_scenario
    some = simulate_scenario(load_config(overrides=overrides), channels=("acc_bL1_y", "acc_c_y"))
    assert list(some.channels) == ["acc_bL1_y", "acc_c_y"]
    for name in some.channels:
        np.testing.assert_array_equal(some.channels[name], everything.channels[name])
    assert set(everything.channels) == set(CHANNELS)


def test_the_healthy_sources_are_off_by_default_and_each_can_be_switched_on():
    scenario = load_config()
    assert not scenario.interference.on and not scenario.measurement.on
    for key in ("modulation_depth", "looseness_rel", "process_noise_rel", "distractor_rel"):
        turned = load_config(overrides={f"interference.{key}": 0.5,
                                        "interference.modulation_harmonics": 2})
        assert turned.interference.healthy_on, key
