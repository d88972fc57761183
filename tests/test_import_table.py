"""Import from a label table: every file format written here, the round trip of
samples, labels, rates, speeds and geometry, cutting, and each bad input named in
one line with its row, with nothing written."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from datagen.cli import main as cli
from datagen.physics.bearings import Bearing, characteristic_frequencies
from datagen.dataset import open_dataset, read_records, verify
from datagen.importing import RecordingError, TableError, import_table, read_table

from importdata import (BPFI_ORDER, FORMATS, G, GEOMETRY, SUFFIX, full_scale, inner_race_signal,
                        write_channels, write_csv_table, write_toml_table)

FS, N, RPM = 12000.0, 6000, 1500.0
# Formats whose files hold variables: the rate and the speed are read from them.
HOLDS_RATE = {"mat", "mat73", "npz"}
HOLDS_SPEED = {"mat", "mat73", "npz", "csv", "parquet"}


def _channels(seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {"DE": inner_race_signal(FS, N, RPM / 60, seed), "FE": rng.normal(0, 0.1, N)}


def _row(fmt: str, path: Path, sources: dict[str, str], channels: dict) -> dict:
    row = {"file": path.name, "recording_id": "rec-1", "machine_id": "rig-a", "load": "2 kN",
           "split": "val", "fault_type": "inner", "fault_location": "test",
           "fault_width_mm": 0.3, "fault_depth_mm": 0.1,
           "bearings": {"test": {**GEOMETRY, "contact_angle_deg": 0.0}, "fan": "6203-2RS"},
           "channels": {"acc_DE": sources["DE"], "acc_FE": sources["FE"]}}
    if fmt == "wav":
        row["scale_to_m_per_s2"] = full_scale(np.column_stack(list(channels.values()))) * G
    else:
        row["unit"] = "g"
    if fmt in HOLDS_RATE:
        row["fs_from"] = "fs"
    elif fmt != "wav":
        row["fs_hz"] = FS
    if fmt in HOLDS_SPEED:
        row.update(speed_from="rpm", speed_unit="rpm")
    else:
        row["speed_rpm"] = RPM
    return row


def _table(tmp_path: Path, rows: list[dict], kind: str = "toml") -> Path:
    write = write_toml_table if kind == "toml" else write_csv_table
    return write(tmp_path / f"labels.{kind}", rows)


def run_cli(argv: list[str], capsys) -> tuple[int, list[str], list[str]]:
    code = cli.main([str(a) for a in argv])
    captured = capsys.readouterr()
    return code, captured.out.splitlines(), captured.err.strip().splitlines()


@pytest.mark.parametrize("fmt", FORMATS)
def test_every_format_round_trips_samples_labels_rate_speed_and_geometry(fmt, tmp_path):
    channels = _channels()
    path = tmp_path / f"rec{SUFFIX[fmt]}"
    sources = write_channels(fmt, path, channels, FS, RPM)
    kind = "csv" if FORMATS.index(fmt) % 2 else "toml"     # both table formats, alternating
    out = import_table(_table(tmp_path, [_row(fmt, path, sources, channels)], kind),
                       tmp_path / "ds")
    assert verify(out) == []
    data = open_dataset(out)
    assert data.channels == ["acc_DE", "acc_FE"]
    meta = read_records(out, columns=[*data.scalar_names, "acc_DE", "acc_FE"]).iloc[0]
    assert (meta["record_id"], meta["run_id"], meta["machine_id"], meta["load"], meta["split"]) \
        == ("rec-1", "rec-1", "rig-a", "2 kN", "val")
    assert (meta["fault_type"], meta["fault_location"]) == ("inner", "test")
    assert (meta["fault_width_mm"], meta["fault_depth_mm"]) == (0.3, 0.1)
    assert meta["fs"] == FS and meta["n_samples"] == N
    assert meta["hp_speed_hz"] == pytest.approx(RPM / 60) and math.isnan(meta["lp_speed_hz"])
    assert meta["bpfi_hz"] == pytest.approx(BPFI_ORDER * RPM / 60, rel=1e-4)
    assert meta["bpfi_order"] == pytest.approx(BPFI_ORDER, rel=1e-4)
    assert meta["bearing_model"] == "9x7.94/39.04mm"
    test, fan = meta["machine_bearings"]
    assert (test["position"], test["n_balls"], test["contact_angle_deg"]) == ("test", 9, 0.0)
    assert test["ball_diameter_mm"] == pytest.approx(7.94)
    assert test["pitch_diameter_mm"] == pytest.approx(39.04)
    assert (fan["position"], fan["bearing_model"], fan["n_balls"]) == ("fan", "6203-2RS", 8)
    assert (test["inner_ring_order"], test["outer_ring_order"]) == (1.0, 0.0)
    for name, raw in (("acc_DE", channels["DE"]), ("acc_FE", channels["FE"])):
        got = np.asarray(meta[name], dtype=np.float64)
        # WAV holds 16 bits: within half a step of its full scale; the rest float32.
        step = full_scale(np.column_stack(list(channels.values()))) * G / 32768 \
            if fmt == "wav" else 0.0
        np.testing.assert_allclose(got, raw * G, rtol=1e-6, atol=step / 2 + 1e-6)
    entry = data.manifest["config"]["recordings"][0]
    assert entry["fs_source"] == ("fs" if fmt in HOLDS_RATE else
                                  "the file's header" if fmt == "wav" else "fs_hz")
    assert entry["speed_source"] == ("rpm" if fmt in HOLDS_SPEED else "speed_rpm")


def test_csv_and_toml_tables_give_the_same_rows(tmp_path):
    rows = [{"file": "a.npy", "fault_type": "ball", "bearings": {"de": "6205-2RS"},
             "channels": {"acc_x": "[0]"}, "fs_hz": 1000.0, "speed_hz": 20.0,
             "fault_width_in": 0.007, "speed_profile_hz": [(0.0, 10.0), (1.0, 20.0)]}]
    del rows[0]["speed_hz"]
    from_toml = read_table(_table(tmp_path, rows, "toml"))
    from_csv = read_table(_table(tmp_path, rows, "csv"))
    assert [r.values for r in from_toml] == [r.values for r in from_csv]
    row = from_csv[0]
    assert row["fault_type"] == "rolling_element"          # the older spelling reads
    assert row["fault_width_mm"] == pytest.approx(0.007 * 25.4)
    assert math.isnan(row["fault_depth_mm"])               # a fault of unknown depth
    assert (row["recording_id"], row["machine_id"], row["split"]) == ("a", "measured", "test")
    assert row["fault_location"] == "de" and row.scale_to_m_per_s2 == 1.0


def test_toml_defaults_are_shared_and_rows_override_them(tmp_path):
    np.save(tmp_path / "a.npy", np.ones(100))
    path = tmp_path / "labels.toml"
    path.write_text('[defaults]\nbearings = { de = "6205-2RS" }\nchannels = { acc_x = "" }\n'
                    'fs_hz = 1000.0\nspeed_hz = 20.0\nunit = "mV"\nsensitivity_mv_per_g = 100.0\n'
                    '[[recording]]\nfile = "a.npy"\nfault_type = "normal"\n'
                    '[[recording]]\nfile = "a.npy"\nrecording_id = "b"\nfault_type = "normal"\n'
                    'speed_rpm = 600.0\n')
    first, second = read_table(path)
    assert first["speed_hz"] == 20.0 and second["speed_rpm"] == 600.0
    assert first.scale_to_m_per_s2 == pytest.approx(G / 100)    # 100 mV per g
    assert (first["fault_width_mm"], first["fault_depth_mm"]) == (0.0, 0.0)


def test_long_recordings_are_cut_into_records_of_one_run(tmp_path):
    np.save(tmp_path / "a.npy", np.arange(1050, dtype=float))
    row = {"file": "a.npy", "fault_type": "outer", "bearings": {"de": "6205-2RS"},
           "channels": {"acc_x": ""}, "fs_hz": 1000.0, "speed_hz": 20.0, "record_s": 0.25,
           "split": "train"}
    out = import_table(_table(tmp_path, [row]), tmp_path / "ds")
    df = read_records(out, columns=["record_id", "run_id", "split", "n_samples", "acc_x"])
    assert list(df["record_id"]) == ["a-000", "a-001", "a-002", "a-003"]
    assert set(df["run_id"]) == {"a"} and set(df["split"]) == {"train"}
    assert list(df["n_samples"]) == [250] * 4                  # the last 50 samples dropped
    np.testing.assert_array_equal(np.concatenate(list(df["acc_x"])), np.arange(1000))
    entry = open_dataset(out).manifest["config"]["recordings"][0]
    assert entry["records"] == 4 and entry["record_samples"] == 250


def test_contact_angle_and_a_turning_outer_ring_give_their_lines(tmp_path):
    np.save(tmp_path / "a.npy", np.ones(1000))
    angle = 15.17
    row = {"file": "a.npy", "fault_type": "outer", "channels": {"acc_x": ""}, "fs_hz": 20000.0,
           "speed_rpm": 2000.0, "bearings": {"b1": {"n_balls": 16, "ball_diameter_mm": 8.4,
                                                    "pitch_diameter_mm": 71.5,
                                                    "contact_angle_deg": angle},
                                             "b2": {"model": "6205-2RS",
                                                    "rotating_ring": "outer"}}}
    out = import_table(_table(tmp_path, [row], "csv"), tmp_path / "ds")
    meta = read_records(out).iloc[0]
    b1, b2 = meta["machine_bearings"]
    assert b1["contact_angle_deg"] == pytest.approx(angle)
    ratio = 8.4 / 71.5 * math.cos(math.radians(angle))
    assert b1["bpfi_order"] == pytest.approx(16 / 2 * (1 + ratio))
    assert b1["bpfo_order"] == pytest.approx(16 / 2 * (1 - ratio))
    assert meta["bpfo_hz"] == pytest.approx(16 / 2 * (1 - ratio) * 2000 / 60)
    assert (b2["inner_ring_order"], b2["outer_ring_order"]) == (0.0, 1.0)
    catalog = Bearing.from_geometry("x", 9, 7.94e-3, 39.04e-3)
    assert b2["bpfo_order"] == pytest.approx(characteristic_frequencies(catalog, 0, 1)["bpfo"],
                                             rel=1e-3)


def test_a_tachometer_gives_the_speed_at_every_sample(tmp_path):
    fs, n = 5000.0, 20000
    t = np.arange(n) / fs
    speed = 20.0 + 2.5 * t                                     # a ramp, 20 to 30 Hz
    phase = np.cumsum(speed) / fs
    pulses = 2.5 * (1 + np.sin(2 * np.pi * 2 * phase))          # two pulses a revolution
    np.savez(tmp_path / "run.npz", acc=np.sin(2 * np.pi * phase), tacho=pulses)
    row = {"file": "run.npz", "fault_type": "normal", "bearings": {"de": "6205-2RS"},
           "channels": {"acc_x": "acc"}, "fs_hz": fs, "tacho_from": "tacho",
           "pulses_per_rev": 2, "record_samples": 5000}
    out = import_table(_table(tmp_path, [row]), tmp_path / "ds")
    df = read_records(out, columns=["record_id", "hp_speed_hz", "bpfi_hz", "tacho_hz"])
    tacho = np.concatenate(list(df["tacho_hz"]))
    inner = slice(500, n - 500)            # away from the ends, held at their pulses
    np.testing.assert_allclose(tacho[inner], speed[inner], atol=0.1)
    np.testing.assert_allclose(df["hp_speed_hz"], [np.mean(speed[k * 5000:(k + 1) * 5000])
                                                   for k in range(4)], atol=0.05)
    np.testing.assert_allclose(df["bpfi_hz"], BPFI_ORDER * df["hp_speed_hz"], rtol=1e-3)


def test_a_speed_profile_and_a_speed_signal(tmp_path):
    n, fs = 2000, 1000.0
    np.savez(tmp_path / "run.npz", acc=np.zeros(n), rpm=np.linspace(600.0, 1200.0, n))
    base = {"file": "run.npz", "fault_type": "normal", "bearings": {"de": "6205-2RS"},
            "channels": {"acc_x": "acc"}, "fs_hz": fs}
    rows = [{**base, "recording_id": "signal", "speed_from": "rpm", "speed_unit": "rpm"},
            {**base, "recording_id": "profile", "speed_profile_hz": [(0.0, 10.0), (2.0, 20.0)]}]
    out = import_table(_table(tmp_path, rows), tmp_path / "ds")
    df = read_records(out, columns=["record_id", "hp_speed_hz", "tacho_hz"]).set_index("record_id")
    np.testing.assert_allclose(df.loc["signal", "tacho_hz"], np.linspace(10.0, 20.0, n), rtol=1e-6)
    np.testing.assert_allclose(df.loc["profile", "tacho_hz"], 10.0 + 5.0 * np.arange(n) / fs,
                               rtol=1e-6)
    assert df.loc["profile", "hp_speed_hz"] == pytest.approx(14.9975)


# Bad input: one line naming the row, exit 2 for the table, 1 for the data; nothing written

def _good(tmp_path: Path) -> dict:
    np.savez(tmp_path / "a.npz", x=np.ones(1000), y=np.ones(1000), z=np.ones(999),
             bad=np.array([1.0, np.nan, np.inf, 2.0]), zero=0.0, rate=-5.0)
    return {"file": "a.npz", "fault_type": "inner", "bearings": {"de": "6205-2RS"},
            "channels": {"acc_x": "x"}, "fs_hz": 12000.0, "speed_hz": 30.0}


@pytest.mark.parametrize("change, code, needle", [
    ({"file": "missing.npz"}, 1, "missing.npz: no such file"),
    ({"channels": {"acc_x": "acc"}}, 1, "no variable or column 'acc' (it has: x, y, z, bad, "),
    ({"channels": {"acc_x": "q*"}}, 1, "no variable or column 'q*'"),
    ({"bearings": {"de": "6299-XX"}}, 2, "unknown bearing '6299-XX'"),
    ({"speed_hz": 0.0}, 2, "speed_hz = 0.0: expected a number in [0.1, 2000]"),
    ({"speed_hz": -30.0}, 2, "speed_hz = -30.0"),
    ({"speed_hz": "fast"}, 2, "speed_hz = 'fast': expected a number"),
    ({"speed_hz": None, "speed_rpm": 0.0}, 2, "speed_rpm = 0.0: expected a number in [6, 120000]"),
    ({"speed_hz": None, "speed_from": "zero", "speed_unit": "hz"}, 1,
     "zero: speed 0 Hz: expected a number in [0.1, 2000] Hz"),
    ({"fs_hz": 0.0}, 2, "fs_hz = 0.0: expected a number in [1, 1e+08]"),
    ({"fs_hz": None, "fs_from": "rate"}, 1, "rate = [-5.0]: expected one sampling rate"),
    ({"fs_hz": None}, 1, "holds no sampling rate: give fs_hz or fs_from"),
    ({"channels": {"acc_x": "bad"}}, 1, "bad holds 2 NaN or infinite sample(s)"),
    ({"channels": {"acc_x": "x", "acc_z": "z"}}, 1,
     "channels of different lengths {'acc_x': 1000, 'acc_z': 999}"),
    ({"record_samples": 2000}, 1, "1000 samples, shorter than one record of 2000"),
    ({"record_s": 1.0}, 1, "1000 samples, shorter than one record of 12000"),
    ({"fault_type": "crack"}, 2, "fault_type = 'crack': expected one of normal, inner"),
    ({"fault_location": "fe"}, 2, "fault_location = 'fe': expected one of the bearings: de"),
    ({"speed_rpm": 1800.0}, 2, "expected exactly one of speed_hz, speed_rpm"),
    ({"unit": "mV"}, 2, "sensitivity_mv_per_g goes with unit mV or V"),
    ({"colour": "red"}, 2, "unknown key 'colour'"),
    ({"channels": {"x": "x"}}, 2, "channel 'x': expected acc_"),
    ({"bearings": {"de": {"n_balls": 9, "ball_diameter_mm": 8.0}}}, 2,
     "missing pitch_diameter_mm"),
    ({"speed_hz": 1797.0}, 1, "3 x BPFI of de (6205-2RS) at 1797 Hz is 29193.4 Hz, not below "
                              "fs/2 = 6000 Hz"),
])
def test_bad_input_is_named_in_one_line_with_its_row(tmp_path, capsys, change, code, needle):
    row = {k: v for k, v in {**_good(tmp_path), **change}.items() if v is not None}
    out = tmp_path / "ds"
    for kind in ("toml", "csv"):
        table = _table(tmp_path, [row], kind)
        got, _, err = run_cli(["import", "table", table, "--out", out], capsys)
        assert (got, len(err)) == (code, 1), err
        assert needle in err[0] and f"labels.{kind} row 1" in err[0], err[0]
        assert "Traceback" not in err[0] and not out.exists()


def test_the_row_with_the_problem_is_named(tmp_path):
    rows = [_good(tmp_path), {**_good(tmp_path), "recording_id": "second", "fs_hz": -1.0}]
    with pytest.raises(TableError, match=r"labels.toml row 2 fs_hz = -1.0"):
        import_table(_table(tmp_path, rows), tmp_path / "ds")
    rows[1] = {**rows[0]}
    with pytest.raises(TableError, match=r"row 2 \(a\): recording_id also in row 1"):
        import_table(_table(tmp_path, rows), tmp_path / "ds")
    rows[1] = {**rows[0], "recording_id": "b", "bearings": {"de": "6203-2RS"}}
    with pytest.raises(TableError, match="machine 'measured' has other bearings in row 1"):
        import_table(_table(tmp_path, rows), tmp_path / "ds")
    assert not (tmp_path / "ds").exists()


def test_a_pattern_names_one_variable_or_the_ones_it_matches(tmp_path):
    np.savez(tmp_path / "a.npz", X1_DE=np.ones(100), X1_FE=np.ones(100))
    row = {"file": "a.npz", "fault_type": "normal", "bearings": {"de": "6205-2RS"},
           "channels": {"acc_x": "*_DE"}, "fs_hz": 12000.0, "speed_hz": 30.0}
    out = import_table(_table(tmp_path, [row]), tmp_path / "ds")
    assert open_dataset(out).manifest["config"]["recordings"][0]["variables"] == {"acc_x": "X1_DE"}
    row["channels"] = {"acc_x": "X1_*"}
    with pytest.raises(RecordingError, match=r"'X1_\*' matches several: X1_DE, X1_FE"):
        import_table(_table(tmp_path, [row]), tmp_path / "ds2")


def test_a_multichannel_array_needs_an_index(tmp_path):
    np.save(tmp_path / "a.npy", np.ones((500, 3)))
    row = {"file": "a.npy", "fault_type": "normal", "bearings": {"de": "6205-2RS"},
           "channels": {"acc_x": ""}, "fs_hz": 12000.0, "speed_hz": 30.0}
    with pytest.raises(RecordingError, match=r"holds 3 channels \(shape \(500, 3\)\)"):
        import_table(_table(tmp_path, [row]), tmp_path / "ds")
    row["channels"] = {"acc_x": "[3]"}
    with pytest.raises(RecordingError, match=r"\[3\]: index out of range, it holds 3"):
        import_table(_table(tmp_path, [row]), tmp_path / "ds")


def test_lines_above_nyquist_warn_on_request(tmp_path, capsys):
    row = {**_good(tmp_path), "speed_hz": 1797.0}
    table = _table(tmp_path, [row])
    code, out, err = run_cli(["import", "table", table, "--out", tmp_path / "ds",
                              "--nyquist", "warn"], capsys)
    assert code == 0 and not any("warning" in line for line in out)
    assert len(err) == 1 and err[0].startswith("warning: ") and "not below fs/2 = 6000 Hz" in err[0]
    assert open_dataset(tmp_path / "ds").manifest["config"]["warnings"] == [err[0][9:]]


def test_the_command_prints_one_line_per_recording(tmp_path, capsys):
    rows = [_good(tmp_path), {**_good(tmp_path), "recording_id": "b", "fault_type": "normal",
                              "record_samples": 250}]
    code, out, err = run_cli(["import", "table", _table(tmp_path, rows, "csv"),
                              "--out", tmp_path / "ds"], capsys)
    assert code == 0 and err == []
    assert out[0].split()[:3] == ["a", "inner", "de"] and "1800 rpm (30 Hz), BPFI 162.46, BPFO" in out[0]
    assert out[1].split()[:2] == ["b", "normal"] and out[1].endswith("4 record(s)")
    assert out[-1] == f"{tmp_path / 'ds'}: 5 records, channels acc_x"
    config = json.loads((tmp_path / "ds" / "manifest.json").read_text())["config"]
    assert config["table"] == "labels.csv" and len(config["table_sha256"]) == 64


def test_the_ims_table_imports_files_laid_out_like_the_set(tmp_path, capsys):
    """configs/labels/ims_set2.toml on files written like the IMS set's: tab-separated
    text without a header or a suffix, four columns, under 2nd_test/."""
    from datagen.config import config_dir
    table = config_dir() / "labels" / "ims_set2.toml"
    rows = read_table(table, root=tmp_path)
    (tmp_path / "2nd_test").mkdir()
    rng = np.random.default_rng(0)
    for row in rows:
        np.savetxt(row["file"], rng.normal(0.0, 0.1, (400, 4)), delimiter="\t", fmt="%.3f")
    code, out, err = run_cli(["import", "table", table, "--root", tmp_path,
                              "--out", tmp_path / "ds"], capsys)
    assert code == 0 and err == [], err
    meta = read_records(tmp_path / "ds").set_index("record_id")
    assert len(meta) == 20 and open_dataset(tmp_path / "ds").channels == \
        ["acc_b1", "acc_b2", "acc_b3", "acc_b4"]
    last = meta.loc["ims2-984"]
    assert (last["fault_type"], last["fault_location"], last["fs"]) == ("outer", "bearing_1", 20000.0)
    # the set's published lines at 2000 rpm: BPFO 236.4 Hz, BPFI 296.9 Hz
    assert last["bpfo_hz"] == pytest.approx(236.4, abs=0.05)
    assert last["bpfi_hz"] == pytest.approx(296.9, abs=0.05)
    assert meta.loc["ims2-001", "fault_type"] == "normal"
    assert [b["position"] for b in last["machine_bearings"]] == [f"bearing_{k}" for k in range(1, 5)]


@pytest.mark.parametrize("suffix", [".mat", ".parquet", ".csv"])
def test_a_variable_or_column_of_text_is_named(tmp_path, suffix):
    import h5py
    import pandas as pd
    path = tmp_path / f"a{suffix}"
    if suffix == ".mat":             # MATLAB 7.3 stores text as uint16 codes, class char
        write_channels("mat73", path, {"x": np.ones(100)}, FS, RPM)
        with h5py.File(path, "a") as f:
            f.create_dataset("label", data=np.frombuffer(b"i\0r\0", "<u2")[:, None]) \
                .attrs["MATLAB_class"] = np.bytes_("char")
        needle = "label holds MATLAB char, not numbers"
    else:
        frame = pd.DataFrame({"x": np.ones(100), "label": ["ir"] * 100})
        frame.to_parquet(path) if suffix == ".parquet" else frame.to_csv(path, index=False)
        needle = "column label holds large_string, not numbers" if suffix == ".parquet" else \
            "label is not a real numeric vector"
    row = {"file": path.name, "fault_type": "normal", "bearings": {"de": "6205-2RS"},
           "channels": {"acc_x": "x", "acc_y": "label"}, "fs_hz": FS, "speed_rpm": RPM}
    with pytest.raises(RecordingError, match=needle):
        import_table(_table(tmp_path, [row]), tmp_path / "ds")
