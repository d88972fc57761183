"""detect_bpfi on measured CWRU drive-end signals, imported through the built-in
label table and read through the records layer, with its default threshold.

The threshold was set on noise alone (see
diagnostics.representations.envelope_lines.detect_bpfi), never on these files; they only
check the method on real signals.
"""

import numpy as np
import pytest
from scipy import signal

from datagen.importing import cwru
from datagen.physics.bearings import machine_position
from datagen.dataset import machine_of, open_dataset
from diagnostics.representations.envelope_lines import detect_bpfi

NUMBERS = (97, 105, 169, 209)


@pytest.fixture(scope="module")
def drive_end(cwru_dir, tmp_path_factory) -> dict[int, tuple[np.ndarray, float, float, float]]:
    """{file number: (DE acceleration in m/s^2, fs in Hz, BPFI in Hz, shaft speed in Hz)};
    the 48 kHz normal baseline decimated by 4 to 12 kHz."""
    paths = [next(cwru_dir.glob(f"{number}_*.mat")) for number in NUMBERS]
    out = cwru.import_cwru(paths, tmp_path_factory.mktemp("cwru") / "dataset")
    records = open_dataset(out).read(columns=["run_id", "fs", "hp_speed_hz", "machine_bearings",
                                              "acc_DE"])
    found = {}
    for _, record in records.iterrows():
        x, fs = np.asarray(record["acc_DE"], dtype=np.float64), record["fs"]
        if fs == 48000.0:
            x, fs = signal.decimate(x, 4, ftype="fir", zero_phase=True), 12000.0
        bearing = machine_position(machine_of(record["machine_bearings"]), "drive_end")
        found[int(record["run_id"].removeprefix("cwru-"))] = (
            x, fs, bearing.line_hz("bpfi", record["hp_speed_hz"]),
            bearing.inner_ring_hz(record["hp_speed_hz"]))
    return found


@pytest.mark.parametrize("number", [105, 169, 209])
def test_inner_race_faults_are_detected(drive_end, number):
    x, fs, bpfi_hz, shaft_hz = drive_end[number]
    result = detect_bpfi(x, fs, bpfi_hz, shaft_hz)
    assert result.detected, f"file {number}: score {result.score_db:.1f} dB"
    lower, upper = result.sidebands
    assert lower.found and upper.found, f"file {number}: no shaft-rate sidebands"
    # The measured line sits up to 0.3 % (5 bins of 0.1 Hz) below the kinematic BPFI
    # of the stored rpm (slip, rpm reading): within the a-priori search window, but
    # not within one bin of it. Within one bin, it is the centre of its sidebands.
    assert abs(result.error_hz) <= result.tolerance_hz, f"file {number}: {result.error_hz:.3f} Hz"
    centre_hz = (lower.estimated_hz + upper.estimated_hz) / 2
    assert abs(result.estimated_fault_hz - centre_hz) <= result.bin_hz
    assert abs(upper.estimated_hz - lower.estimated_hz - 2 * shaft_hz) <= 0.005 * 2 * shaft_hz


def test_normal_baseline_is_not_detected(drive_end):
    x, fs, bpfi_hz, shaft_hz = drive_end[97]
    result = detect_bpfi(x, fs, bpfi_hz, shaft_hz)
    assert not result.detected, f"file 97: score {result.score_db:.1f} dB"
