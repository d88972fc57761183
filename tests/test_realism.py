"""The realism report (datagen.realism, ``datagen compare``): the window statistics
against signals whose lines are known, coverage and the classifiers' AUC against
tables whose difference is known, the command on small synthetic datasets (its
options, its files, its one-line errors), and the shared measured recordings (CWRU
at $CWRU_DIR or ../shared/realdata/cwru, HIT-SM MFS at $HITSM_MFS_DIR or
../shared/realdata/hitsm_mfs; skipped without them)."""
from __future__ import annotations

import csv
import json
import math

import numpy as np
import pandas as pd
import pytest

from datagen.cli.main import main
from datagen.config import ConfigError, config_dir
from datagen.dataset import DatasetError, open_dataset, write_records
from datagen.importing import import_table
from datagen.importing.cwru import import_cwru
from datagen.realism import STATISTICS, compare, read_realism, window_statistics
from datagen.realism.compare import compare_class
from datagen.realism.statistics import line_levels, level_db
from datagen.realism.summary import classifier_auc, coverage, statistic_auc
from datagen.realism.windows import (Windowing, dataset_windows, plan_windows, read_records,
                                     select_records)

from tinydata import JIS6306_ORDERS, one_bearing_machine, synthetic_row

FS = 12000.0
SHAFT_HZ = 30.0
BPFI_HZ = JIS6306_ORDERS["bpfi"] * SHAFT_HZ            # 147.5 Hz
BEARING_HZ = [SHAFT_HZ, *(JIS6306_ORDERS[k] * SHAFT_HZ for k in ("bpfi", "bpfo", "bsf", "ftf"))]


def impacts(n: int, fs: float, rate_hz: float, rng, carrier_hz: float = 2200.0,
            noise: float = 0.05) -> np.ndarray:
    """Decaying 2.2 kHz rings struck at rate_hz in white noise."""
    x = rng.normal(0.0, noise, n)
    k = np.arange(int(0.004 * fs))
    ring = np.exp(-k / (0.0005 * fs)) * np.sin(2 * np.pi * carrier_hz * k / fs)
    for start in (np.arange(0.0, n / fs, 1.0 / rate_hz) * fs).astype(int):
        m = min(len(ring), n - start)
        x[start:start + m] += ring[:m]
    return x


def _record(record_id: str, fault: str, fs: float, seconds: float, rng, channels, **fields):
    n = int(fs * seconds)
    signal = impacts(n, fs, BPFI_HZ, rng) if fault == "inner" else rng.normal(0.0, 0.3, n)
    return synthetic_row(record_id, "test", fault, {c: signal if i == 0 else
                                                    rng.normal(0.0, 1.0, n)
                                                    for i, c in enumerate(channels)},
                         fs=fs, shaft_hz=SHAFT_HZ, **fields)


@pytest.fixture(scope="module")
def datasets(tmp_path_factory):
    """A simulated-like dataset (6 normal and 6 inner runs of 1 s at 12 kHz on the
    seats, a clean and a noisy record each) and a measured-like one (3 and 3
    recordings of 2 s at 24 kHz, drive end): {"sim": root, "measured": root}."""
    rng = np.random.default_rng(1)
    folder = tmp_path_factory.mktemp("realism")
    sim = []
    for i, fault in enumerate(["normal"] * 6 + ["inner"] * 6):
        clean = _record(f"run{i}/clean", fault, FS, 1.0, rng, ("acc_bR1_y", "acc_bL1_y"))
        noisy = {**clean, "record_id": f"run{i}/white0", "snr_db": 0.0, "noise_kind": "white",
                 "noise_seed": i, "acc_bR1_y": clean["acc_bR1_y"] + rng.normal(0, 3.0, 12000)}
        sim += [clean, noisy]
    measured = [_record(f"rec{i}/clean", fault, 2 * FS, 2.0, rng, ("acc_DE", "acc_FE"),
                        fault_location="drive_end", machine_bearings=one_bearing_machine("drive_end"))
                for i, fault in enumerate(["normal"] * 3 + ["inner"] * 3)]
    roots = {"sim": folder / "sim", "measured": folder / "measured"}
    write_records(roots["sim"], sim, {"source": "test"})
    write_records(roots["measured"], measured, {"source": "test"})
    return roots


# ---------------------------------------------------------------- the statistics

def test_a_line_of_known_prominence_is_measured_as_such():
    """A line 10 times its background's median reads 20 dB: the peak is the largest bin
    within 1.5 % of the line, the background the median within 15 % without it."""
    freqs = np.arange(6001.0)
    rng = np.random.default_rng(0)
    spectrum = rng.uniform(0.5, 1.5, (1, freqs.size))
    background = np.median(spectrum[0, 170:231][np.abs(np.arange(170, 231) - 200) > 3])
    spectrum[0, 202] = 10 * background             # 1 % off the line: still its peak
    spectrum[0, 240] = 1000.0                       # 20 % off: neither peak nor background
    peak, floor = line_levels(freqs, spectrum, np.array([[200.0]]), 3000.0)
    assert floor[0, 0] == pytest.approx(background)
    assert level_db(peak, floor)[0, 0] == pytest.approx(20.0)
    # A neighbourhood beyond the support (an SES of a 220 Hz wide band) is no line.
    assert np.isnan(line_levels(freqs, spectrum, np.array([[200.0]]), 220.0)[0][0, 0])


def test_the_statistics_of_known_signals():
    rng = np.random.default_rng(2)
    n = int(FS)
    t = np.arange(n) / FS
    x = np.stack([impacts(n, FS, BPFI_HZ, rng), rng.normal(size=n),
                  np.sin(2 * np.pi * 300.0 * t)])
    stats = window_statistics(x, FS, [BEARING_HZ] * 3)
    assert list(stats.columns) == list(STATISTICS) and len(stats) == 3
    faulted, noise, tone = stats.iloc[0], stats.iloc[1], stats.iloc[2]
    # The impacts' line stands out at BPFI and its harmonics, in the kurtogram's band
    # and in the fixed band of their ringing, not at BPFO or 2 x BSF.
    for name in ("bpfi_db@kurtogram", "bpfi_2x_db@kurtogram", "bpfi_db@1.5-3kHz"):
        assert faulted[name] > 20, name
    assert faulted["bpfo_db@kurtogram"] < 8 and faulted["bsf_2x_db@kurtogram"] < 8
    assert 1500 <= faulted["kurtogram_centre_hz"] <= 3000 and faulted["kurtosis"] > 3
    # Noise: no line, a Gaussian's kurtosis; a tone: a crest factor of sqrt(2) (the
    # high-pass's edges, mirrored, add 0.2 dB; 2.4 dB without the mirror), all its power
    # in one octave.
    assert max(abs(noise[f"{line}_db@kurtogram"]) for line in ("bpfi", "bpfo", "ftf")) < 10
    assert abs(noise["kurtosis"]) < 0.3
    assert tone["crest_factor_db"] == pytest.approx(20 * math.log10(math.sqrt(2)), abs=0.3)
    assert tone["octave_250-500Hz_db"] > -0.1 and tone["octave_1000-2000Hz_db"] < -40
    assert faulted["envelope_floor_db"] < noise["envelope_floor_db"]


def test_bands_above_the_nyquist_are_nan():
    """A fixed band or an octave above the windows' Nyquist, or above their record's
    (a record resampled up holds nothing there), is NaN."""
    rng = np.random.default_rng(3)
    x = rng.normal(size=(2, 8000))
    stats = window_statistics(x, 8000.0, [BEARING_HZ] * 2, nyquist_hz=[4000.0, 2500.0])
    assert stats["bpfi_db@3-5.5kHz"].isna().all() and stats["octave_4000-6000Hz_db"].isna().all()
    assert stats["bpfi_db@1.5-3kHz"].notna().tolist() == [True, False]
    assert stats["octave_2000-4000Hz_db"].notna().tolist() == [True, False]


# ------------------------------------------------------ coverage and the AUCs

def _table(rng, recordings: int, per: int, shift: float = 0.0, shifted: int = 0,
           spread: float = 0.0, prefix: str = "r") -> pd.DataFrame:
    """Windows of standard normal statistics, the first ``shifted`` moved by ``shift``;
    each recording's windows share an offset of sd ``spread``."""
    n = recordings * per
    values = rng.normal(size=(n, len(STATISTICS)))
    values += np.repeat(rng.normal(0.0, spread, (recordings, len(STATISTICS))), per, axis=0)
    values[:, :shifted] += shift
    table = pd.DataFrame(values, columns=list(STATISTICS))
    table["group"] = [f"{prefix}{i // per}" for i in range(n)]
    return table


def test_coverage_and_a_statistics_auc_by_hand():
    sim = np.arange(101.0)                          # p1 = 1, p99 = 99
    assert coverage(sim, [0.0, 1.0, 50.0, 99.0, 100.0, math.nan]) == pytest.approx(0.6)
    assert statistic_auc([1.0, 2.0], [3.0, 4.0]) == 1.0
    assert statistic_auc([3.0, 4.0], [1.0, 2.0]) == 0.0
    assert statistic_auc([1.0, 2.0], [2.0, 1.0]) == 0.5
    assert math.isnan(coverage(sim, [math.nan])) and math.isnan(statistic_auc([], [1.0]))


def test_the_same_distribution_is_covered_and_cannot_be_told_apart():
    rng = np.random.default_rng(4)
    entry = compare_class(_table(rng, 30, 5, prefix="s"), _table(rng, 30, 5, prefix="m"))
    covered = [s["coverage"] for s in entry["statistics"].values()]
    assert np.mean(covered) > 0.95
    assert 0.35 < entry["classifier"]["auc"] < 0.65 and entry["classifier"]["folds"] == 5


def test_clearly_different_windows_are_told_apart_by_what_differs():
    rng = np.random.default_rng(5)
    entry = compare_class(_table(rng, 30, 5, prefix="s"),
                          _table(rng, 10, 5, shift=6.0, shifted=3, prefix="m"))
    assert entry["classifier"]["auc"] > 0.95
    assert {s["statistic"] for s in entry["separating"][:3]} == set(STATISTICS[:3])
    assert all(entry["statistics"][name]["coverage"] < 0.1 for name in STATISTICS[:3])
    assert entry["statistics"][STATISTICS[0]]["auc"] > 0.99


def test_the_folds_keep_each_recording_on_one_side_of_the_split():
    """Recordings that differ from one another but come from one distribution on both
    sides: a classifier that saw windows of a test recording would tell them apart;
    with the folds grouped by recording it cannot."""
    rng = np.random.default_rng(6)
    sim = _table(rng, 12, 6, spread=3.0, prefix="s")
    meas = _table(rng, 12, 6, spread=3.0, prefix="m")
    grouped = classifier_auc(sim[list(STATISTICS)], meas[list(STATISTICS)], sim["group"],
                             meas["group"])["auc"]
    windows = classifier_auc(sim[list(STATISTICS)], meas[list(STATISTICS)],
                             [f"s{i}" for i in range(len(sim))],
                             [f"m{i}" for i in range(len(meas))])["auc"]
    assert grouped < 0.75 and windows > 0.9


def test_one_measured_recording_gives_no_classifier_auc():
    rng = np.random.default_rng(7)
    entry = compare_class(_table(rng, 10, 3, prefix="s"), _table(rng, 1, 5, prefix="m"))
    assert entry["classifier"]["auc"] is None
    assert "measured 1" in entry["classifier"]["note"]


# ------------------------------------------------------------- on datasets

def test_records_are_read_on_the_channel_of_their_bearing(datasets):
    sim, meas = open_dataset(datasets["sim"]), open_dataset(datasets["measured"])
    windowing = Windowing(FS, 0.5)
    planned = plan_windows(meas, read_records(meas), windowing)
    assert set(planned["channel"]) == {"acc_DE"} and set(planned["n_windows"]) == {4}
    assert set(plan_windows(sim, read_records(sim), windowing)["channel"]) == {"acc_bR1_y"}
    forced = plan_windows(meas, read_records(meas), windowing, {"drive_end": "acc_FE"})
    assert set(forced["channel"]) == {"acc_FE"}
    with pytest.raises(ConfigError, match="acc_XX"):
        plan_windows(meas, read_records(meas), windowing, {"*": "acc_XX"})


def test_records_are_selected_by_noise_level_class_and_number():
    meta = pd.DataFrame({"record_id": [f"r{i}" for i in range(8)],
                         "fault_type": ["normal", "inner"] * 4,
                         "noise_kind": ["none", "none", "white", "pink"] * 2,
                         "snr_db": [math.inf, math.inf, 0.0, 10.0] * 2})
    assert len(select_records(meta)) == 4
    assert len(select_records(meta, "clean,0")) == 6
    picked = select_records(meta, ("clean", 0.0, 10.0), max_records=3, seed=1)
    assert picked["fault_type"].value_counts().to_dict() == {"normal": 3, "inner": 3}
    assert picked.equals(select_records(meta, ("clean", 0.0, 10.0), max_records=3, seed=1))
    with pytest.raises(ConfigError, match="snr"):
        select_records(meta, "loud")


def test_each_window_has_its_lines_at_its_own_speed_from_the_tachometer(tmp_path):
    """A record whose shaft runs at 30 Hz for a second, then at 45 Hz, with impacts at
    BPFI all along: with its tachometer trace each window's BPFI line stands out; at
    the record's mean speed (37.5 Hz) neither would."""
    rng = np.random.default_rng(8)
    n = int(FS)
    signal = np.concatenate([impacts(n, FS, BPFI_HZ, rng), impacts(n, FS, 1.5 * BPFI_HZ, rng)])
    tacho = np.repeat([SHAFT_HZ, 1.5 * SHAFT_HZ], n)
    mean_hz = float(tacho.mean())
    row = synthetic_row("ramp/clean", "test", "inner", {"acc_DE": signal}, fs=FS,
                        shaft_hz=mean_hz, fault_location="drive_end",
                        machine_bearings=one_bearing_machine("drive_end"),
                        tacho_hz=tacho.astype(np.float32))
    write_records(tmp_path / "ramp", [row], {"source": "test"})
    data = open_dataset(tmp_path / "ramp")
    planned = plan_windows(data, read_records(data), Windowing())
    windows = dataset_windows(data, planned, Windowing(), workers=1)
    assert len(windows) == 2 and (windows["bpfi_db@kurtogram"] > 15).all()
    at_mean = window_statistics(signal.reshape(2, n), FS,
                                [[b * mean_hz / SHAFT_HZ for b in BEARING_HZ]] * 2)
    assert (at_mean["bpfi_db@kurtogram"] < 10).all()


def test_the_statistics_are_the_same_in_worker_processes(datasets):
    data = open_dataset(datasets["measured"])
    planned = plan_windows(data, read_records(data), Windowing(FS, 0.5))
    here = dataset_windows(data, planned, Windowing(FS, 0.5), workers=1)
    there = dataset_windows(data, planned, Windowing(FS, 0.5), workers=2)
    pd.testing.assert_frame_equal(here, there)


def test_the_same_dataset_on_both_sides_is_covered_and_cannot_be_told_apart(datasets):
    result = compare(datasets["sim"], [datasets["sim"]], window_s=0.25, snr="clean,0",
                     workers=1)
    comparison, = result.report["comparisons"]
    assert set(comparison["classes"]) == {"normal", "inner"}
    for entry in comparison["classes"].values():
        assert entry["classifier"]["auc"] == pytest.approx(0.5)
        covered = [s["coverage"] for s in entry["statistics"].values()
                   if s["coverage"] is not None]
        assert min(covered) >= 0.9


def test_the_command_writes_the_report_the_table_and_the_figure(datasets, tmp_path, capsys):
    out, figure = tmp_path / "realism.json", tmp_path / "realism.png"
    assert main(["compare", str(datasets["sim"]), str(datasets["measured"]), "--workers", "1",
                 "--out", str(out), "--figure", str(figure), "--no-progress"]) == 0
    table = capsys.readouterr().out
    report = read_realism(out)
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert report["simulated"]["records"] == 12        # the clean records only, by default
    assert report["measured"][0]["windows"] == 12 and report["measured"][0]["channels"] == {
        "acc_DE": 12}
    comparison, = report["comparisons"]
    inner, normal = comparison["classes"]["inner"], comparison["classes"]["normal"]
    for side in ("simulated", "measured"):
        assert (inner["statistics"]["bpfi_db@kurtogram"][side]["p50"]
                > normal["statistics"]["bpfi_db@kurtogram"][side]["p50"] + 10)
    assert inner["classifier"]["folds"] == 3 and inner["measured"]["recordings"] == 3
    assert "-- inner:" in table and "classifier AUC" in table and "bpfi_db@kurtogram" in table
    assert main(["compare", str(datasets["sim"]), str(datasets["measured"]), "--workers", "1",
                 "--snr", "0", "--max-records", "2", "--window-s", "0.5", "--out", str(out),
                 "--no-progress"]) == 0
    report = read_realism(out)
    assert report["simulated"]["records"] == 4 and report["simulated"]["windows"] == 8
    assert report["settings"]["snr"] == [0.0]


def _exit_code(argv: list[str]) -> int:
    """The command's exit code, argparse's own (it exits) included."""
    try:
        return main(argv)
    except SystemExit as exit:
        return exit.code


@pytest.mark.parametrize("extra, code, words", [
    (["--target-fs", "-3"], 2, "--target-fs"),
    (["--window-s", "0.001"], 2, "the kurtogram needs"),
    (["--snr", "loud"], 2, "snr 'loud'"),
    (["--channel", "drive_end=ACC"], 2, "--channel"),
    (["--channel", "drive_end=acc_XX"], 2, "'acc_XX' (for drive_end): not stored"),
    (["--figure", "x.jpg"], 2, "--figure"),
    (["--split", "holdout"], 2, "--split"),
    (["--snr", "33"], 1, "no record at noise level 33"),
    (["--window-s", "5"], 1, "no record holds a window of 5 s"),
])
def test_a_bad_option_is_one_line(datasets, capsys, extra, code, words):
    assert _exit_code(["compare", str(datasets["sim"]), str(datasets["measured"]),
                       "--workers", "1", *extra]) == code
    err = capsys.readouterr().err
    assert words in err and len(err.strip().splitlines()) == 1


def test_a_missing_or_damaged_dataset_is_one_line(datasets, tmp_path, capsys):
    assert main(["compare", str(datasets["sim"]), str(tmp_path / "nowhere")]) == 1
    assert "no such folder" in capsys.readouterr().err
    damaged = tmp_path / "damaged"
    write_records(damaged, [_record("r/clean", "normal", FS, 1.0, np.random.default_rng(0),
                                    ("acc_DE",), fault_location="drive_end",
                                    machine_bearings=one_bearing_machine("drive_end"))], {})
    shard = next((damaged / "records").glob("*.parquet"))
    shard.write_bytes(shard.read_bytes()[:-100])
    assert main(["compare", str(datasets["sim"]), str(damaged), "--workers", "1"]) == 1
    err = capsys.readouterr().err
    assert "run datagen verify" in err and len(err.strip().splitlines()) == 1
    outer = tmp_path / "outer"
    write_records(outer, [_record("r/clean", "outer", FS, 1.0, np.random.default_rng(0),
                                  ("acc_DE",))], {})
    with pytest.raises(DatasetError, match="no class has windows on both sides"):
        compare(datasets["sim"], [outer], workers=1)


NAR_SWEEP = """
seed = 3
[base]
simulation.duration_s = 0.3
simulation.settle_s = 0.05
simulation.fs_hz = 12800.0
[sweep.random]
"operating.cage_phase_deg" = { uniform = [0.0, 360.0] }
[[sweep.group]]
name = "normal"
realizations = 2
grid = { "fault.type" = "normal" }
[[sweep.group]]
name = "inner"
realizations = 2
grid = { "fault.type" = "inner", "fault.width_mm" = 1.0 }
[noise]
kinds = ["white"]
snr_db = [0.0]
[split]
train = 1.0
val = 0.0
test = 0.0
[output]
layout = "noise_at_read"
channels = ["acc_bR1_y", "acc_bL1_y"]
"""


def test_a_noise_at_read_dataset_gives_its_noisy_records(tmp_path, datasets):
    """The noisy records of a noise_at_read dataset, whose signals the shards do not
    hold, are drawn when read: at 0 dB a window's floor and kurtosis move."""
    from datagen.generation.generator import generate
    (tmp_path / "sweep.toml").write_text(NAR_SWEEP)
    generate(tmp_path / "sweep.toml", tmp_path / "nar", workers=1, progress=False)
    options = {"window_s": 0.25, "workers": 1}
    clean = compare(tmp_path / "nar", [datasets["measured"]], **options)
    noisy = compare(tmp_path / "nar", [datasets["measured"]], snr="0", **options)
    assert clean.report["simulated"]["records"] == noisy.report["simulated"]["records"] == 4
    a, b = (r.windows[r.windows["side"] == "simulated"] for r in (clean, noisy))
    assert not np.allclose(a["kurtosis"], b["kurtosis"])


# ------------------------------------------------- the shared measured recordings

HITSM_TABLE = config_dir() / "labels" / "hitsm_mfs.toml"


def _medians(root) -> pd.DataFrame:
    """The median BPFI and BPFO prominences (kurtogram band) of the normal, inner and
    outer windows of a dataset, on the first record of each recording."""
    data = open_dataset(root)
    records = read_records(data)
    records = records[records["fault_type"].isin(["normal", "inner", "outer"])]
    planned = plan_windows(data, records.groupby("run_id").head(1), Windowing())
    windows = dataset_windows(data, planned, Windowing(), workers=1)
    return windows.groupby("fault_type")[["bpfi_db@kurtogram", "bpfo_db@kurtogram"]].median()


def test_the_hitsm_mfs_label_table_imports_every_file(hitsm_mfs_dir, tmp_path):
    out = import_table(HITSM_TABLE, tmp_path / "mfs", root=hitsm_mfs_dir, progress=False)
    data = open_dataset(out)
    meta = data.read()
    assert data.channels == ["acc_NDE"] and len(meta) == 21 * 5
    assert set(meta["fault_location"]) == {"non_drive_end"} and set(meta["split"]) == {"test"}
    assert sorted(meta["hp_speed_hz"].unique()) == [10.0, 15.0, 20.0]
    widths = meta.groupby(["fault_type", "run_id"])["fault_width_mm"].first()
    assert widths["inner"]["mfs-ir2-600"] == pytest.approx(0.54, abs=0.01)
    assert widths["outer"]["mfs-or8-900"] == pytest.approx(3.28, abs=0.01)
    assert meta.loc[meta["fault_type"] == "inner", "bpfi_hz"].max() == pytest.approx(108.3, abs=0.1)
    with open(hitsm_mfs_dir / "MANIFEST.tsv", newline="") as f:
        sha = {row["file"]: row["sha256"] for row in csv.DictReader(f, delimiter="\t")}
    listed = json.loads((out / "manifest.json").read_text())["config"]["recordings"]
    assert {r["file"]: r["sha256"] for r in listed} == sha


def test_the_measured_faults_lines_stand_above_the_healthy_ones(cwru_dir, hitsm_mfs_dir,
                                                                tmp_path):
    """On both machines (CWRU's normal, an inner- and an outer-race recording; every
    HIT-MFS recording's first second) the faults' lines stand 8 dB over the healthy."""
    files = [next(cwru_dir.glob(f"{n}_*.mat")) for n in (97, 105, 130)]
    cwru = import_cwru(files, tmp_path / "cwru", progress=False)
    mfs = import_table(HITSM_TABLE, tmp_path / "mfs", root=hitsm_mfs_dir, progress=False)
    for root in (cwru, mfs):
        medians = _medians(root)
        bpfi, bpfo = medians["bpfi_db@kurtogram"], medians["bpfo_db@kurtogram"]
        assert bpfi["inner"] > bpfi["normal"] + 8, (root, medians)
        assert bpfo["outer"] > bpfo["normal"] + 8, (root, medians)
