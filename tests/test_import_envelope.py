"""A synthetic inner-race fault with a known BPFI, written to files and imported from
a label table: the envelope analysis finds its line at the BPFI the records hold,
and finds none in a healthy recording."""
from __future__ import annotations

import numpy as np
import pytest

from datagen.physics.bearings import machine_position
from datagen.dataset import machine_of, open_dataset
from datagen.importing import import_table
from diagnostics.representations.envelope_lines import detect_bpfi

from importdata import BPFI_ORDER, GEOMETRY, inner_race_signal, write_channels, write_csv_table

FS, SECONDS, SHAFT_HZ = 12000.0, 4.0, 29.5


@pytest.mark.parametrize("fmt", ["mat73", "wav"])
def test_the_envelope_finds_the_bpfi_of_an_imported_inner_race_fault(tmp_path, fmt):
    n = int(FS * SECONDS)
    rows = []
    for name, signal in (("faulty", inner_race_signal(FS, n, SHAFT_HZ, seed=1)),
                         ("healthy", np.random.default_rng(2).normal(0.0, 0.3, n))):
        path = tmp_path / f"{name}.{'mat' if fmt == 'mat73' else 'wav'}"
        sources = write_channels(fmt, path, {"DE": signal}, FS, 60 * SHAFT_HZ)
        rows.append({"file": path.name, "fault_type": "inner" if name == "faulty" else "normal",
                     "bearings": {"drive_end": GEOMETRY}, "channels": {"acc_DE": sources["DE"]},
                     "speed_rpm": 60 * SHAFT_HZ, "record_s": 2.0,
                     **({"fs_from": "fs", "unit": "g"} if fmt == "mat73"
                        else {"scale_to_m_per_s2": 1.0})})
    out = import_table(write_csv_table(tmp_path / "labels.csv", rows), tmp_path / "ds")
    records = open_dataset(out).read(columns=["record_id", "fault_type", "fs", "bpfi_hz",
                                              "hp_speed_hz", "machine_bearings", "acc_DE"])
    assert len(records) == 4
    for _, record in records.iterrows():
        assert record["bpfi_hz"] == pytest.approx(BPFI_ORDER * SHAFT_HZ, rel=1e-4)
        bearing = machine_position(machine_of(record["machine_bearings"]), "drive_end")
        result = detect_bpfi(np.asarray(record["acc_DE"], dtype=np.float64), record["fs"],
                             bearing.line_hz("bpfi", record["hp_speed_hz"]),
                             bearing.inner_ring_hz(record["hp_speed_hz"]))
        if record["fault_type"] == "inner":
            assert result.detected, f"{record['record_id']}: score {result.score_db:.1f} dB"
            assert abs(result.error_hz) <= result.bin_hz
            assert all(side.found for side in result.sidebands)
        else:
            assert not result.detected, f"{record['record_id']}: score {result.score_db:.1f} dB"
