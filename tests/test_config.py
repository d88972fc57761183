"""Bad configurations give one line naming the key, the value and what is allowed."""
import pytest

from datagen.config import ConfigError, load_config, parse_assignment
from datagen.physics.scenario import SCHEMA


def error_of(**overrides):
    with pytest.raises(ConfigError) as info:
        load_config(overrides={k.replace("__", "."): v for k, v in overrides.items()})
    message = str(info.value)
    assert "\n" not in message
    return message


def test_paper_config_loads_with_every_model_md_value():
    cfg = load_config()
    assert cfg.operating.hp_speed_hz == 30.0
    assert cfg.masses.hp_disc_kg == 14.06
    assert cfg.stiffness.casing_foundation_v_n_per_m == 2.5e9
    assert cfg.damping.lp_disc_ns_per_m == 2200.0
    assert cfg.catalog["JIS6306"].contact_stiffness_n_per_m1p5 == 13.34e9
    assert cfg.catalog["SKF6002"].clearance_um == 2.0
    assert cfg.fault.location == "support_right"


def test_unknown_key_is_named():
    message = error_of(fault__widht_mm=0.3)
    assert "fault.widht_mm" in message and "width_mm" in message


def test_wrong_type_is_named_with_value():
    message = error_of(operating__hp_speed_hz="fast")
    assert "operating.hp_speed_hz" in message and "'fast'" in message and "number" in message


def test_out_of_range_gives_the_range():
    message = error_of(operating__hp_speed_hz=-5.0)
    assert "operating.hp_speed_hz" in message and "-5.0" in message and "[1, 500]" in message


def test_bad_choice_lists_choices():
    message = error_of(fault__type="crack")
    assert "fault.type" in message and "inner" in message and "rolling_element" in message


def test_one_fault_vocabulary_with_the_older_spellings_accepted():
    """Configs and records name faults alike (datagen.physics.faults); 'none' and 'ball', the
    older config spellings, still read, as normal and rolling_element."""
    for given, label in (("none", "normal"), ("ball", "rolling_element"), ("cage", "cage"),
                         ("rolling_element", "rolling_element")):
        assert load_config(overrides={"fault.type": given}).fault.type == label


def test_unknown_bearing_lists_the_catalog():
    message = error_of(bearings__support="NOPE")
    assert "bearings.support" in message and "6205-2RS" in message


def test_missing_file_is_one_line(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        load_config(tmp_path / "absent.toml")


def test_malformed_toml_is_one_line(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[operating\nhp_speed_hz = 3")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(path)


def test_a_file_that_is_not_text_is_one_line(tmp_path):
    path = tmp_path / "binary.toml"
    path.write_bytes(b"\xff\xfe garbage")
    with pytest.raises(ConfigError, match="binary.toml: not UTF-8 text"):
        load_config(path)


def test_user_config_overrides_and_adds_a_bearing(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text('[operating]\nhp_speed_hz = 45\n[bearings]\nsupport = "MY1"\n'
                    '[catalog.MY1]\nouter_race_diameter_mm = 60.0\ninner_race_diameter_mm = 40.0\n'
                    'n_balls = 10\ncontact_stiffness_n_per_m1p5 = 1e10\nclearance_um = 3.0\n')
    cfg = load_config(path)
    assert cfg.operating.hp_speed_hz == 45.0
    assert cfg.bearings.support == "MY1"
    assert cfg.masses.casing_kg == 50.0


def test_assignment_parsing():
    assert parse_assignment("fault.type=outer") == ("fault.type", "outer")
    assert parse_assignment("operating.hp_speed_hz=42") == ("operating.hp_speed_hz", 42)
    assert parse_assignment("simulation.split_at_defect_edges=false") == (
        "simulation.split_at_defect_edges", False)
    with pytest.raises(ConfigError):
        parse_assignment("no_equals_sign")


VARIABILITY = ("speed", "slip", "measurement", "interference")


def test_the_variability_tables_default_to_off():
    cfg = load_config()
    assert cfg.speed.profile == "constant"
    assert cfg.slip.mean == cfg.slip.std == cfg.slip.pocket_clearance_mm == 0
    assert cfg.measurement.resonances == 0 and cfg.measurement.highpass_high_hz == 0
    assert cfg.measurement.gain_low_db == cfg.measurement.gain_high_db == 0
    assert all(getattr(cfg.interference, k) == 0 for k in
               ("shaft_rel", "mesh_rel", "line_rel", "impulse_rel"))


@pytest.mark.parametrize("key", [f"{section}.{key}" for section in VARIABILITY
                                 for key in SCHEMA[section]])
def test_every_variability_key_is_checked_and_named(key):
    section, name = key.split(".")
    field = SCHEMA[section][name]
    wrong = 12 if field.kind is str else "many"
    message = error_of(**{key.replace(".", "__"): wrong})
    assert key in message and repr(wrong) in message
    if field.high is not None:
        message = error_of(**{key.replace(".", "__"): field.high * 2 + 1})
        assert key in message and f"{field.high:g}]" in message


@pytest.mark.parametrize("overrides, match", [
    ({"slip.mean": 1.0}, "slip.mean = 1.0: expected a number in [0, 0.5]"),
    ({"slip.std": -0.01}, "slip.std = -0.01: expected a number in [0, 0.1]"),
    ({"measurement.q_low": -5.0}, "measurement.q_low = -5.0: expected a number in [0.5, 1000]"),
    ({"measurement.q_low": 50.0}, "measurement.q_low = 50.0: expected at most measurement.q_high"),
    ({"measurement.resonances": 1, "measurement.resonance_low_hz": 20000.0,
      "measurement.resonance_high_hz": 30000.0},
     "measurement.resonance_low_hz = 20000.0: expected at most 0.4 x simulation.fs_hz = 10240 Hz"),
    ({"measurement.highpass_high_hz": 10.0}, "measurement.highpass_low_hz = 0.0: expected above 0"),
    ({"measurement.resonances": 4}, "measurement.resonances = 4: expected an integer in [0, 3]"),
    ({"interference.impulse_rate_hz": 5.0, "interference.impulse_low_hz": 12000.0,
      "interference.impulse_high_hz": 12000.0}, "interference.impulse_low_hz = 12000.0"),
    ({"interference.impulse_decay_low_ms": 9.0}, "impulse_decay_low_ms = 9.0: expected at most"),
    ({"interference.reference": "twin"},
     "interference.reference = 'twin': expected one of record, healthy"),
    ({"speed.profile": "ramp", "speed.ramp_end_factor": 0.02},
     "speed.ramp_end_factor = 0.02: the ramp from operating.hp_speed_hz = 30 Hz would end at "
     "0.6 Hz"),
])
def test_bad_variability_values_are_one_line_naming_the_key(overrides, match):
    message = error_of(**{k.replace(".", "__"): v for k, v in overrides.items()})
    assert match in message
