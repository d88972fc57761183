"""detect_bpfi on measured CWRU drive-end signals, with its default threshold.

The threshold was set on noise alone (see diagnostics.envelope.detect_bpfi), never
on these files; they only check the method on real signals.
"""
from pathlib import Path

import numpy as np
import pytest
from scipy import io, signal

from diagnostics.envelope import detect_bpfi

BPFI_ORDER = 5.4152  # SKF 6205 drive-end bearing (README of the data)


def load_drive_end(folder: Path, number: int) -> tuple[np.ndarray, float, float]:
    """(DE acceleration in g, fs in Hz, shaft speed in Hz) of file ``number``; the
    48 kHz normal baseline is decimated by 4 to 12 kHz."""
    paths = sorted(folder.glob(f"{number}_*.mat"))
    assert len(paths) == 1, f"file {number}: expected one .mat, found {paths}"
    mat = io.loadmat(paths[0])
    de = [key for key in mat if key.endswith("_DE_time")]
    rpm = [key for key in mat if key.endswith("RPM")]
    assert len(de) == 1 and len(rpm) == 1, f"{paths[0].name}: variables {sorted(mat)}"
    x = np.asarray(mat[de[0]], dtype=float).ravel()
    fs = 48000.0 if "_48k" in paths[0].name else 12000.0
    if fs == 48000.0:
        x, fs = signal.decimate(x, 4, ftype="fir", zero_phase=True), 12000.0
    return x, fs, float(np.asarray(mat[rpm[0]]).ravel()[0]) / 60


@pytest.mark.parametrize("number", [105, 169, 209])
def test_inner_race_faults_are_detected(cwru_dir, number):
    x, fs, shaft_hz = load_drive_end(cwru_dir, number)
    bpfi_hz = BPFI_ORDER * shaft_hz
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


def test_normal_baseline_is_not_detected(cwru_dir):
    x, fs, shaft_hz = load_drive_end(cwru_dir, 97)
    result = detect_bpfi(x, fs, BPFI_ORDER * shaft_hz, shaft_hz)
    assert not result.detected, f"file 97: score {result.score_db:.1f} dB"
