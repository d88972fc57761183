"""Label tables without friction: MATLAB 5 structs by a dotted path, per-machine
defaults, ids and manifest entries that keep the file's path, geometry in inches, a
fault as an arc, a note, float WAV files, the summary's speeds and lines, a warning
for a speed far from its machine's, and the aliases a user types."""
from __future__ import annotations

import math
import re

import numpy as np
import pytest
import scipy.io
import scipy.io.wavfile

from datagen.dataset import open_dataset, read_records
from datagen.importing import RecordingError, TableError, import_table, read_recording, read_table

from importdata import GEOMETRY, write_toml_table
from test_import_table import run_cli

FS = 12000.0
X = np.random.default_rng(0).normal(size=4000)


def _row(file: str, **keys) -> dict:
    return {"file": file, "fault_type": "normal", "bearings": {"de": "6205-2RS"},
            "channels": {"acc_x": ""}, "fs_hz": FS, "speed_hz": 30.0, **keys}


def _struct_file(tmp_path):
    scipy.io.savemat(tmp_path / "rig.mat", {"bearing": {"gs": X[:, None], "sr": FS,
                                                        "meta": {"rpm": 1800.0}},
                                            "FTF": 0.4})
    return tmp_path / "rig.mat"


def test_a_struct_field_is_read_by_its_dotted_path(tmp_path):
    _struct_file(tmp_path)
    rows = read_table(write_toml_table(tmp_path / "t.toml", [{
        "file": "rig.mat", "fault_type": "normal", "bearings": {"de": "6205-2RS"},
        "channels": {"acc_x": "bearing.gs"}, "fs_from": "bearing.sr",
        "speed_from": "bearing.meta.rpm", "speed_unit": "rpm"}]))
    recording = read_recording(rows[0])
    np.testing.assert_array_equal(recording.channels["acc_x"], X)
    assert (recording.fs_hz, recording.speed_hz) == (FS, 30.0)
    assert recording.variables == {"acc_x": "bearing.gs"}


@pytest.mark.parametrize("spec, needle", [
    ("bearing.xx", "bearing has no field 'xx' (it has: gs, sr, meta)"),
    ("bearing", "bearing is a MATLAB struct (fields: gs, sr, meta): name one of them, e.g. "
                "bearing.gs"),
    ("FTF.gs", "FTF is a MATLAB double, not a struct: no field 'gs'"),
    ("bearing.gs.x", "bearing.gs is not a struct (float64, shape (4000, 1)): no field 'x'")])
def test_a_wrong_struct_path_names_the_fields(tmp_path, spec, needle):
    _struct_file(tmp_path)
    rows = read_table(write_toml_table(tmp_path / "t.toml", [_row(
        "rig.mat", channels={"acc_x": spec})]))
    with pytest.raises(RecordingError, match=re.escape(f"t.toml row 1 (rig): rig.mat: {needle}")):
        read_recording(rows[0])


def test_a_struct_is_bounded_as_a_whole_before_it_is_loaded(tmp_path, monkeypatch):
    _struct_file(tmp_path)
    rows = read_table(write_toml_table(tmp_path / "t.toml", [_row(
        "rig.mat", channels={"acc_x": "bearing.gs"})]))
    monkeypatch.setattr("datagen.importing.recording.HEADER_BYTES", 0)
    monkeypatch.setattr(scipy.io, "loadmat", lambda *a, **k: pytest.fail("loadmat called"))
    with pytest.raises(RecordingError, match=r"rig.mat: bearing decodes to \d+ bytes, above "
                                             r"the limit of 8000 \(8 bytes a sample"):
        read_recording(rows[0], max_samples=1000)


MACHINES = '''
[defaults]
fault_type = "normal"
speed_hz = 30.0
[machine.rig-a]
bearings = { de = "6205-2RS" }
channels = { acc_x = "" }
fs_hz = 12000.0
load = "2 kN"
[machine.rig-b]
bearings = { fe = "6203-2RS" }
channels = { acc_x = "" }
fs_hz = 24000.0
'''


def recordings(*rows: str) -> str:
    """[[recording]] tables of a file and a machine_id each (``file:machine[:load]``)."""
    out = []
    for row in rows:
        file, machine, *load = row.split(":")
        out += ["[[recording]]", f'file = "{file}"', f'machine_id = "{machine}"']
        out += [f'load = "{value}"' for value in load]
    return "\n".join(out) + "\n"


def test_machine_tables_give_their_rows_defaults(tmp_path):
    for name in ("a", "b", "c"):
        np.save(tmp_path / f"{name}.npy", X)
    (tmp_path / "t.toml").write_text(MACHINES + recordings("a.npy:rig-a", "b.npy:rig-a:4 kN",
                                                           "c.npy:rig-b"))
    rows = read_table(tmp_path / "t.toml")
    assert [(r["machine_id"], r["load"], r["fs_hz"], r["bearings"][0].position) for r in rows] \
        == [("rig-a", "2 kN", FS, "de"), ("rig-a", "4 kN", FS, "de"), ("rig-b", "", 24000.0, "fe")]


def test_a_machine_id_that_names_no_machine_table_names_those_there_are(tmp_path):
    (tmp_path / "t.toml").write_text(MACHINES + recordings("a.npy:rig_a"))
    with pytest.raises(TableError) as err:
        read_table(tmp_path / "t.toml")
    assert str(err.value) == ("t.toml row 1: machine_id 'rig_a' names no [machine.NAME] table: "
                              "expected one of rig-a, rig-b (or bearings in the row)")


def test_a_machine_table_no_recording_names_is_a_warning(tmp_path, capsys):
    np.save(tmp_path / "a.npy", X)
    (tmp_path / "t.toml").write_text(MACHINES + recordings("a.npy:rig-a"))
    out = import_table(tmp_path / "t.toml", tmp_path / "d", progress=False)
    assert open_dataset(out).manifest["config"]["warnings"] == [
        "[machine.rig-b]: no recording has machine_id 'rig-b', so its keys are not used"]
    code, out, err = run_cli(["import", "table", tmp_path / "t.toml", "--out", tmp_path / "e"],
                             capsys)
    assert code == 0 and err == ["warning: [machine.rig-b]: no recording has machine_id "
                                 "'rig-b', so its keys are not used"]


@pytest.mark.parametrize("body, needle", [
    ('[machine.rig-a]\nfile = "x.npy"', "[machine.rig-a]: file belongs to a recording"),
    ('[machine.rig-a]\nspeed = 3', "[machine.rig-a]: unknown key 'speed'"),
    ('machine = 3', "machine: expected [machine.NAME] tables of row keys")])
def test_a_bad_machine_table_is_one_line(tmp_path, body, needle):
    (tmp_path / "t.toml").write_text(body + '\n[[recording]]\nfile = "a.npy"\n')
    with pytest.raises(TableError, match=re.escape(needle)):
        read_table(tmp_path / "t.toml")


def test_files_of_one_name_in_two_folders_get_ids_from_their_paths(tmp_path, capsys):
    for folder in ("left", "right"):
        (tmp_path / folder).mkdir()
        np.save(tmp_path / folder / "run.npy", X)
    table = write_toml_table(tmp_path / "t.toml", [_row("left/run.npy", note="first rig"),
                                                   _row("right/run.npy")])
    out = import_table(table, tmp_path / "ds", progress=False)
    entries = open_dataset(out).manifest["config"]["recordings"]
    assert [(e["recording_id"], e["file"]) for e in entries] == [("left-run", "left/run.npy"),
                                                                 ("right-run", "right/run.npy")]
    assert entries[0]["note"] == "first rig" and "note" not in entries[1]
    table = write_toml_table(tmp_path / "t2.toml", [_row("left/run.npy"), _row("left/run.npy")])
    code, _, err = run_cli(["import", "table", table, "--out", tmp_path / "ds2"], capsys)
    assert code == 2 and err == ["datagen: error: t2.toml row 2 (left-run): recording_id also "
                                 "in row 1; set recording_id to tell them apart"]


def test_geometry_in_inches_and_a_fault_as_an_arc(tmp_path):
    np.save(tmp_path / "a.npy", X)
    inches = {"n_balls": 9, "ball_diameter_in": GEOMETRY["ball_diameter_mm"] / 25.4,
              "pitch_diameter_in": GEOMETRY["pitch_diameter_mm"] / 25.4}
    rows = read_table(write_toml_table(tmp_path / "t.toml", [
        _row("a.npy", recording_id="mm", machine_id="m1", bearings={"de": GEOMETRY}, fault_type="inner",
             fault_width_mm=1.0),
        _row("a.npy", recording_id="in", machine_id="m2", bearings={"de": inches}, fault_type="inner",
             fault_arc_deg=10.0),
        _row("a.npy", recording_id="outer", machine_id="m3", bearings={"de": "6205"}, fault_type="outer",
             fault_arc_deg=10.0)]))
    mm, inch, outer = (r["bearings"][0].bearing for r in rows)
    assert inch.ball_m == pytest.approx(mm.ball_m) and inch.pitch_m == pytest.approx(mm.pitch_m)
    inner_d = GEOMETRY["pitch_diameter_mm"] - GEOMETRY["ball_diameter_mm"]
    assert rows[1]["fault_width_mm"] == pytest.approx(10 / 360 * math.pi * inner_d)
    assert outer.name == "6205-2RS"
    assert rows[2]["fault_width_mm"] == pytest.approx(10 / 360 * math.pi * 46.98)


@pytest.mark.parametrize("keys, needle", [
    ({"fault_type": "rolling_element", "fault_arc_deg": 5.0},
     "fault_arc_deg = 5.0: an arc of a raceway, and a rolling_element fault lies on none"),
    ({"fault_arc_deg": 5.0}, "fault_width_mm = "),
    ({"fault_type": "inner", "fault_arc_deg": 400.0}, "fault_arc_deg = 400.0: expected a number"),
    ({"bearings": {"de": {**GEOMETRY, "ball_diameter_in": 0.3}}},
     "give ball_diameter_mm or ball_diameter_in, not both"),
    ({"bearings": {"de": "62"}}, "unknown bearing '62'")])
def test_bad_inches_arcs_and_names_are_one_line(tmp_path, keys, needle):
    with pytest.raises(TableError, match=re.escape(needle)):
        read_table(write_toml_table(tmp_path / "t.toml", [_row("a.npy", **keys)]))


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_a_float_wav_file_is_read(tmp_path, dtype):
    scipy.io.wavfile.write(tmp_path / "f.wav", int(FS), (X / 8).astype(dtype))
    rows = read_table(write_toml_table(tmp_path / "t.toml", [{
        "file": "f.wav", "fault_type": "normal", "bearings": {"de": "6205-2RS"},
        "channels": {"acc_x": "[0]"}, "speed_hz": 30.0, "scale_to_m_per_s2": 8.0}]))
    recording = read_recording(rows[0])
    assert recording.fs_hz == FS
    np.testing.assert_array_equal(recording.channels["acc_x"],
                                  8.0 * (X / 8).astype(dtype).astype(np.float64))


def test_the_summary_gives_speeds_and_lines_and_warns_of_a_far_speed(tmp_path, capsys):
    for name in ("a", "b", "c"):
        np.save(tmp_path / f"{name}.npy", X)
    table = write_toml_table(tmp_path / "t.toml", [
        _row("a.npy", fs_hz=51200.0), {**_row("b.npy", fs_hz=51200.0), "speed_hz": 20.0},
        _row("c.npy", fs_hz=51200.0, speed_hz=600.0, fault_type="healthy")])
    code, out, err = run_cli(["import", "table", table, "--out", tmp_path / "ds"], capsys)
    assert code == 0
    assert out[0].startswith("a          normal          de        fs 51200 Hz, 1800 rpm "
                             "(30 Hz), BPFI 162.46, BPFO 107.54, BSF 70.70, FTF 11.95 Hz, "
                             "1 record(s)"), out[0]
    warning = ("t.toml row 3 (c): speed 600 Hz (36000 rpm), 20 x the median 30 Hz of "
               "the recordings of machine 'measured' (is the speed in the right unit?)")
    assert err == [f"warning: {warning}"] and not any("warning" in line for line in out)
    assert open_dataset(tmp_path / "ds").manifest["config"]["warnings"] == [warning]
    assert set(read_records(tmp_path / "ds")["fault_type"]) == {"normal"}
