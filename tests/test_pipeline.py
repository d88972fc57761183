"""The diagnostics bench end to end on the quick sweep: train every method, evaluate,
predict, report; and bad input in one line."""
import json
from pathlib import Path
import shutil

import numpy as np
import pandas as pd
import pytest

from datagen.dataset import open_dataset, read_records
from datagen.generation.generator import generate
from diagnostics.cli import main
from diagnostics.methods import METHODS, Method, load_method
from diagnostics.methods.base import METHOD_VERSION
from diagnostics.representations.windows import load_windows
from diagnostics.runfolder import relist


pytestmark = pytest.mark.slow


def test_every_method_reports_metrics_on_the_test_split(trained, quick):
    test_records = set(read_records(quick, split="test")["record_id"])
    for name in METHODS:
        report = json.loads((trained / name / "eval" / "metrics.json").read_text())
        assert report["method"] == name and report["split"] == "test"
        overall = report["windows"]["overall"]
        assert 0.0 <= overall["accuracy"] <= 1.0 and overall["n"] > 0
        assert {"by_snr", "by_speed", "by_severity", "by_location"} <= set(report["windows"])
        assert report["records"]["overall"]["n"] == len(test_records)
        predictions = pd.read_csv(trained / name / "eval" / "predictions.csv")
        assert set(predictions["record_id"]) == test_records
        assert set(predictions["split"]) == {"test"}
        table = pd.read_csv(trained / name / "eval" / "metrics.csv")
        assert {"level", "factor", "group", "accuracy"} <= set(table.columns)
    # Learned methods beat chance by far on this easy sweep.
    for name in ("features-rf", "cnn"):
        report = json.loads((trained / name / "eval" / "metrics.json").read_text())
        assert report["records"]["overall"]["accuracy"] > 0.6


def test_envelope_fits_thresholds_on_val_and_finds_bpfi(trained, quick):
    info = json.loads((trained / "envelope" / "method.json").read_text())
    assert info["trained_on"]["fitted_on"] == "val"
    assert set(info["fitted"]["thresholds_db"]) == {"inner", "outer", "rolling_element"}
    # The search window at BPFI is chosen on val too: the tolerance with the best macro-F1.
    tried = info["trained_on"]["val_macro_f1_by_tolerance"]
    assert list(tried) == ["default", "0.6", "1", "1.5"]
    chosen = info["fitted"]["tolerance_bins"]
    assert tried["default" if chosen is None else f"{chosen:g}"] == max(tried.values())
    # Its window is the whole record (every record of the quick sweep is as long).
    records = read_records(quick, columns=["n_samples"])
    assert info["window"]["length"] == records["n_samples"].min() == 25600
    bpfi = json.loads((trained / "envelope" / "eval" / "metrics.json").read_text())["bpfi"]
    assert bpfi["n_inner_windows"] > 0
    assert bpfi["found_rate"] >= 0.8
    assert bpfi["median_error_bins"] <= 1.0


def test_records_too_short_for_a_window_are_counted_not_dropped_silently(trained, tmp_path,
                                                                          capsys):
    """The envelope's window is a whole quick record (1 s); on a dataset that also
    holds 0.5 s records, evaluate and predict say how many they leave out."""
    sweep = tmp_path / "mixed.toml"
    sweep.write_text(
        'seed = 3\n[base]\nsimulation.settle_s = 0.1\noperating.hp_speed_hz = 30.0\n'
        '[sweep.grid]\n"simulation.duration_s" = [0.5, 1.0]\n'
        '[[sweep.group]]\nname = "normal"\ngrid = { "fault.type" = "normal" }\n'
        '[noise]\nclean = true\n[split]\ntrain = 0.0\nval = 0.0\ntest = 1.0\n')
    mixed = tmp_path / "mixed"
    generate(sweep, mixed, workers=1, progress=False)
    assert sorted(read_records(mixed, columns=["n_samples"])["n_samples"]) == [12800, 25600]
    rundir = trained / "envelope"
    assert main(["evaluate", str(rundir), str(mixed), "--out", str(tmp_path / "eval")]) == 0
    assert "1 test record(s) shorter than one window (25600 samples" in capsys.readouterr().err
    report = json.loads((tmp_path / "eval" / "metrics.json").read_text())
    assert report["records_without_window"] == 1 and report["records"]["overall"]["n"] == 1
    assert main(["predict", str(rundir), str(mixed), "--out", str(tmp_path / "p.csv")]) == 0
    assert "1 test record(s) shorter" in capsys.readouterr().err


def test_evaluate_reports_by_speed_even_when_no_bpfi_is_found(trained, quick, tmp_path, capsys):
    rundir = tmp_path / "envelope"
    shutil.copytree(trained / "envelope", rundir)
    info = json.loads((rundir / "method.json").read_text())
    info["fitted"]["thresholds_db"] = {name: 500.0 for name in info["fitted"]["thresholds_db"]}
    (rundir / "method.json").write_text(json.dumps(info))
    assert main(["evaluate", str(rundir), str(quick), "--out", str(tmp_path / "eval")]) == 0
    out = capsys.readouterr().out
    assert "BPFI found in 0.0% " in out
    assert "speed  30 Hz: accuracy" in out and "speed  45 Hz: accuracy" in out
    bpfi = json.loads((tmp_path / "eval" / "metrics.json").read_text())["bpfi"]
    assert bpfi["found_rate"] == 0.0 and bpfi["median_error_bins"] is None


def test_predictions_do_not_depend_on_the_block_size(trained, quick):
    """Methods score a split block by block; tiny blocks give the same predictions."""
    for name in METHODS:
        method = load_method(trained / name)
        X, _, meta = load_windows(quick, "test", method.window_for(open_dataset(quick)))
        assert len(list(X.blocks(block_samples=50_000))) > 2
        whole_scores, whole_extra = method.decide(X, meta, block_samples=None)
        scores, extra = method.decide(X, meta, block_samples=50_000)
        np.testing.assert_allclose(scores, whole_scores, rtol=1e-6, atol=1e-9)
        assert (scores.argmax(axis=1) == whole_scores.argmax(axis=1)).all()
        pd.testing.assert_frame_equal(extra, whole_extra)


def test_predict_writes_one_row_per_record(trained, quick, tmp_path):
    out = tmp_path / "pred.csv"
    assert main(["predict", str(trained / "features-rf"), str(quick), "--split", "val",
                 "--out", str(out)]) == 0
    frame = pd.read_csv(out)
    assert len(frame) == len(read_records(quick, split="val"))
    assert {"true", "predicted", "score_inner"} <= set(frame.columns)


def test_report_is_one_self_contained_html(trained, tmp_path):
    out = tmp_path / "report.html"
    assert main(["report", *(str(trained / m) for m in METHODS), "--out", str(out)]) == 0
    page = out.read_text()
    assert page.count("data:image/png;base64,") >= 5 + len(METHODS)
    assert "Accuracy against speed" in page
    assert all(name in page for name in METHODS)
    assert "src='http" not in page and "src=\"http" not in page


@pytest.mark.parametrize("argv, code, needle", [
    (["train", "/nonexistent/ds", "--method", "envelope", "--out", "OUT"], 1, "no such folder"),
    (["evaluate", "/nonexistent/run", "DATASET"], 1, "not a trained run folder"),
    (["report", "/nonexistent/run", "--out", "OUT/r.html"], 1, "/nonexistent/run: no such folder"),
    (["report", "/nonexistent/run", "--out", "DATASET/manifest.json"], 2,
     "manifest.json: expected a .html file"),
    (["predict", "/nonexistent/run", "DATASET", "--out", "DATASET/manifest.json"], 2,
     "manifest.json: expected a .csv file"),
    (["predict", "/nonexistent/run", "DATASET", "--out", "OUT/made.csv"], 2,
     "made.csv: a folder, not a .csv file"),
    (["train", "DATASET", "--method", "envelope", "--out", "OUT/env", "--length", "100"], 2,
     "length = 100: the kurtogram needs windows of at least 128 samples"),
    (["train", "DATASET", "--method", "cnn", "--out", "OUT/cnn", "--config", "OUT/table.toml"],
     2, "train = 3: expected a table"),
    (["train", "DATASET", "--method", "cnn", "--out", "OUT/cnn", "--target-fs", "12000",
      "--samples-per-rev", "256"], 2, "not both"),
    (["train", "DATASET", "--method", "features-rf", "--out", "OUT/rf", "--epochs", "3"], 2,
     "features-rf trains no epochs"),
    (["train", "DATASET", "--method", "cnn", "--out", "OUT/cnn", "--epochs", "0"], 2,
     "epochs = 0"),
    (["train", "DATASET", "--method", "cnn", "--out", "OUT/cnn", "--length", "0"], 2,
     "length = 0"),
    (["train", "DATASET", "--method", "envelope", "--out", "OUT/env", "--overlap", "-1"], 2,
     "overlap = -1: expected an integer in [0, length - 1]"),
    (["train", "DATASET", "--method", "features-rf", "--out", "OUT/rf", "--channels", "nochan"],
     2, "channel 'nochan'"),
    (["train", "DATASET", "--method", "features-rf", "--out", "OUT/rf", "--channels",
      "acc_nochan"], 2, "no channel 'acc_nochan'"),
    (["train", "DATASET", "--method", "features-rf", "--out", "OUT/rf", "--channels", ""], 2,
     "channel ''"),
    (["train", "DATASET", "--method", "features-rf", "--out", "OUT/rf", "--seed", "-1"], 2,
     "--seed = -1"),
    (["train", "DATASET", "--method", "features-rf", "--out", "OUT/rf", "--config",
      "OUT/seed.toml"], 2, "seed.toml: seed = -3"),
    (["train", "DATASET", "--method", "features-rf", "--out", "OUT/rf", "--config",
      "OUT/seed.toml", "--seed", "4"], 2, "--seed 4 and"),
    (["train", "DATASET", "--method", "envelope", "--out", "OUT/env", "--config",
      "OUT/typo.toml"], 2, "tolerance_bin"),
    (["train", "DATASET", "--method", "cnn", "--out", "OUT/cnn", "--config", "OUT/lr.toml"], 2,
     "train: "),
    (["train", "DATASET", "--method", "cnn", "--out", "OUT/cnn", "--config",
      "OUT/train_seed.toml"], 2, "give the seed once"),
    (["demo", "--out", "OUT/demo", "--seed", "-1"], 2, "--seed = -1"),
    (["demo", "--out", "OUT"], 2, "not empty and not a demo's folder"),
    (["train", "DATASET", "--method", "features-rf", "--out", "OUT/rf", "--target-fs", "1e9"],
     1, "more than 4 times a record's fs"),
])
def test_bad_input_is_one_line(quick, tmp_path, capsys, monkeypatch, argv, code, needle):
    """One line on stderr; exit 2 for a bad argument, found before any training starts,
    1 for what is found while running."""
    if code == 2:
        for kind in Method.__subclasses__():
            monkeypatch.setattr(kind, "fit", lambda self, *args, **kw: pytest.fail("it trained"))
    for name, text in (("seed", "seed = -3"), ("typo", "tolerance_bin = 1.0"),
                       ("lr", '[train]\nlr = "x"'), ("train_seed", "[train]\nseed = 5"),
                       ("table", "train = 3")):
        (tmp_path / f"{name}.toml").write_text(text + "\n")
    (tmp_path / "made.csv").mkdir()
    manifest = (quick / "manifest.json").read_bytes()
    argv = [a.replace("OUT", str(tmp_path)).replace("DATASET", str(quick)) for a in argv]
    assert main(argv) == code
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0]
    assert not (tmp_path / "demo").exists()
    assert (quick / "manifest.json").read_bytes() == manifest


def _as_version_2(rundir: Path) -> None:
    info = json.loads((rundir / "method.json").read_text())
    info["version"] = 2
    (rundir / "method.json").write_text(json.dumps(info))


def _replaced(name: str, data: bytes):
    """A damage that replaces a run's file, and lists its sha256 in method.json as a user
    who knows the format would (what the method itself then finds)."""
    def damage(rundir: Path) -> None:
        (rundir / name).write_bytes(data)
        relist(rundir, name)
    return damage


def _edit_method_json(edit):
    """A damage that edits method.json's dict in place."""
    def damage(rundir: Path) -> None:
        info = json.loads((rundir / "method.json").read_text())
        edit(info)
        (rundir / "method.json").write_text(json.dumps(info))
    return damage


@pytest.mark.parametrize("name, damage, command, needle", [
    ("features-rf", _replaced("pipeline.skops", b"not a zip"), "evaluate",
     "pipeline.skops: unreadable"),
    ("features-rf", lambda d: (d / "pipeline.skops").write_bytes(b"not a zip"), "evaluate",
     "pipeline.skops: not the file this run saved"),
    ("envelope", _edit_method_json(lambda i: i["fitted"].pop("thresholds_db")), "evaluate",
     "no fitted thresholds_db"),
    ("envelope", _edit_method_json(lambda i: i["fitted"]["thresholds_db"].update(inner="a")),
     "evaluate", "no fitted thresholds_db (a number of dB)"),
    ("features-rf", _edit_method_json(lambda i: i["window"].update(target_fs="x")), "evaluate",
     "method.json: target_fs = 'x': expected a positive rate"),
    ("cnn", _replaced("model.pt", b"not weights"), "evaluate",
     "model.pt: not a readable weights file"),
    ("envelope", _edit_method_json(lambda i: i.pop("params")), "evaluate",
     "method.json: no params"),
    ("features-rf", _as_version_2, "evaluate", "a run of version 2; this package reads version"),
    ("envelope", lambda d: (d / "method.json").write_text(
        '{"method": "svm", "version": %d}' % METHOD_VERSION),
     "evaluate", "method.json: no window, params, fitted, files"),
    ("envelope", _edit_method_json(lambda i: i.update(method="svm")), "evaluate",
     "method 'svm': expected one of envelope"),
    ("envelope", lambda d: (d / "eval" / "metrics.json").write_text("{"), "report",
     "metrics.json: unreadable"),
    ("envelope", lambda d: (d / "eval" / "metrics.json").write_text('{"method": "envelope"}'),
     "report", "missing dataset, dataset_name, split, windows"),
])
def test_a_damaged_run_folder_is_one_line(trained, quick, tmp_path, capsys, name, damage,
                                          command, needle):
    rundir = tmp_path / name
    shutil.copytree(trained / name, rundir)
    damage(rundir)
    argv = ["evaluate", str(rundir), str(quick), "--out", str(tmp_path / "out")] \
        if command == "evaluate" else ["report", str(rundir), "--out", str(tmp_path / "r.html")]
    assert main(argv) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0]
    assert err[0].count("method.json") <= 1


def test_a_run_saved_before_a_window_option_existed_loads_with_its_default(trained, tmp_path):
    rundir = tmp_path / "cnn"
    shutil.copytree(trained / "cnn", rundir)
    info = json.loads((rundir / "method.json").read_text())
    info["window"].pop("highpass_hz")
    (rundir / "method.json").write_text(json.dumps(info))
    assert load_method(rundir).window.highpass_hz is None


def test_a_cnn_keeps_its_order_tracking_and_high_pass(quick, tmp_path):
    """--samples-per-rev and --highpass-hz are stored with the network and used again
    at evaluation."""
    rundir = tmp_path / "cnn"
    assert main(["train", str(quick), "--method", "cnn", "--out", str(rundir), "--epochs", "1",
                 "--samples-per-rev", "256", "--highpass-hz", "500"]) == 0
    window = json.loads((rundir / "method.json").read_text())["window"]
    assert window["samples_per_rev"] == 256.0 and window["target_fs"] is None
    assert window["highpass_hz"] == 500.0
    assert main(["evaluate", str(rundir), str(quick), "--out", str(tmp_path / "eval")]) == 0
    report = json.loads((tmp_path / "eval" / "metrics.json").read_text())
    assert report["window"]["samples_per_rev"] == 256.0
    assert report["window"]["highpass_hz"] == 500.0
    assert report["windows"]["overall"]["n"] > 0


def _train_with_config(quick, tmp_path, method: str, toml: str) -> tuple[Path, dict]:
    """Train a method with a --config TOML; its run folder and method.json."""
    config = tmp_path / "params.toml"
    config.write_text(toml + "\n")
    rundir = tmp_path / method
    assert main(["train", str(quick), "--method", method, "--out", str(rundir),
                 "--config", str(config)]) == 0
    return rundir, json.loads((rundir / "method.json").read_text())


def test_a_feature_baseline_uses_the_time_features_it_is_given(quick, tmp_path):
    rundir, info = _train_with_config(quick, tmp_path, "features-linear",
                                      'time_features = ["kurtosis", "crest_factor"]')
    assert info["params"]["time_features"] == ["kurtosis", "crest_factor"]
    names = load_method(rundir).pipeline_.named_steps["features"].get_feature_names_out()
    assert [n for n in names if n.startswith("time__")] == ["time__ch0_kurtosis",
                                                            "time__ch0_crest_factor"]


def test_an_envelope_tolerance_given_is_kept_and_scored_alone(quick, tmp_path):
    _, info = _train_with_config(quick, tmp_path, "envelope", "tolerance_bins = 1.0")
    assert info["params"]["tolerance_bins"] == 1.0
    assert list(info["trained_on"]["val_macro_f1_by_tolerance"]) == ["1"]


@pytest.mark.parametrize("toml, needle", [
    ('time_features = ["rms", "entropy"]', "'entropy'"),
    ('time_feature = ["rms"]', "unknown parameter(s) time_feature"),
    ('time_features = 5', "bad.toml: time_features = [5]"),
])
def test_bad_feature_parameters_are_one_line(quick, tmp_path, capsys, toml, needle):
    config = tmp_path / "bad.toml"
    config.write_text(toml + "\n")
    assert main(["train", str(quick), "--method", "features-rf", "--out", str(tmp_path / "rf"),
                 "--config", str(config)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0]
    assert not (tmp_path / "rf").exists()


@pytest.mark.parametrize("name, toml, needle", [
    ("features-rf", 'time_features = ["entropy"]', "'entropy'"),
    ("cnn", "[train]\nlearning_rate = 0.1", "learning_rate"),
    ("cnn", "epochs = 5", "unknown parameter(s) epochs"),
    ("cnn", "batch_size = 0", "batch_size = 0"),
    ("envelope", "tolerance_bins = -1", "tolerance_bins = -1"),
])
def test_bad_parameters_leave_the_run_to_be_overwritten_in_place(trained, quick, tmp_path,
                                                                capsys, name, toml, needle):
    rundir = tmp_path / name
    shutil.copytree(trained / name, rundir)
    before = sorted(p.name for p in rundir.iterdir())
    config = tmp_path / "bad.toml"
    config.write_text(toml + "\n")
    assert main(["train", str(quick), "--method", name, "--out", str(rundir),
                 "--config", str(config), "--overwrite"]) == 2
    assert needle in capsys.readouterr().err
    assert sorted(p.name for p in rundir.iterdir()) == before


def test_a_retraining_replaces_the_run_only_once_it_is_saved(trained, quick, tmp_path, capsys):
    rundir = tmp_path / "features-linear"
    shutil.copytree(trained / "features-linear", rundir)
    before = {p.relative_to(rundir): p.read_bytes() for p in rundir.rglob("*") if p.is_file()}
    train = ["train", str(quick), "--method", "features-linear", "--out", str(rundir),
             "--overwrite"]
    assert main([*train, "--target-fs", "10"]) == 1             # fails while fitting
    assert "holds a window of 8192 samples once resampled" in capsys.readouterr().err
    assert {p.relative_to(rundir): p.read_bytes()
            for p in rundir.rglob("*") if p.is_file()} == before
    assert main(train) == 0
    assert not (rundir / "eval").exists() and (rundir / "method.json").is_file()
    # Nothing is left beside it, its lock included.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["features-linear"]


def test_a_run_retired_by_an_interrupted_swap_is_put_back(trained, quick, tmp_path, capsys,
                                                          monkeypatch):
    shutil.copytree(trained / "features-linear", tmp_path / ".run.old")
    train = ["train", str(quick), "--method", "features-linear", "--out"]
    assert main([*train, str(tmp_path / "run")]) == 1
    err = capsys.readouterr().err
    assert "restored from .run.old" in err and "not empty; pass --overwrite" in err
    assert (tmp_path / "run" / "method.json").is_file() and not (tmp_path / ".run.old").exists()
    monkeypatch.chdir(tmp_path / "run")
    assert main([*train, ".", "--overwrite"]) == 2
    assert "the current folder" in capsys.readouterr().err


def test_a_shard_missing_from_a_dataset_is_an_error_not_fewer_records(quick, tmp_path, capsys):
    root = tmp_path / "ds"
    shutil.copytree(quick, root)
    sorted((root / "records").glob("*.parquet"))[-1].unlink()
    assert main(["train", str(root), "--method", "features-linear", "--out",
                 str(tmp_path / "run")]) == 1
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "listed in manifest.json but missing" in err


def test_evaluate_keeps_another_datasets_evaluation_of_the_same_folder_name(trained, quick,
                                                                           tmp_path, capsys):
    rundir = tmp_path / "run"
    shutil.copytree(trained / "features-linear", rundir)
    other = tmp_path / "elsewhere" / quick.name
    shutil.copytree(quick, other)
    assert main(["evaluate", str(rundir), str(quick)]) == 0
    written = rundir / f"eval-{quick.name}-test" / "metrics.json"
    before = written.read_bytes()
    assert main(["evaluate", str(rundir), str(other)]) == 1
    assert "holds the evaluation of another dataset" in capsys.readouterr().err
    assert written.read_bytes() == before
    assert main(["evaluate", str(rundir), str(quick)]) == 0      # the same dataset again


def test_train_refuses_a_non_empty_folder(quick, tmp_path, capsys):
    (tmp_path / "keep.txt").write_text("mine")
    assert main(["train", str(quick), "--method", "features-linear", "--out", str(tmp_path)]) == 1
    assert "not empty" in capsys.readouterr().err
    assert (tmp_path / "keep.txt").read_text() == "mine"


def test_methods_trained_on_simulation_run_unchanged_on_measured_data(trained, cwru_dir, tmp_path):
    """Another fs (12 and 48 kHz), other channels (acc_DE for acc_bR1_y): evaluate as is."""
    from datagen.importing.cwru import import_cwru
    real = import_cwru(sorted(cwru_dir.glob("*.mat")), tmp_path / "cwru")
    for name in METHODS:
        out = tmp_path / f"eval-{name}"
        assert main(["evaluate", str(trained / name), str(real), "--out", str(out)]) == 0
        report = json.loads((out / "metrics.json").read_text())
        assert report["records"]["overall"]["n"] == 8
        assert set(report["alarms"]["records"]) == {"inner_recall", "normal_false_alarm_rate",
                                                    "normal_as_inner_rate"}
        assert report["channels"] == ["acc_DE"]


def test_evaluate_on_a_dask_cluster_writes_the_same_figures(trained, quick, tmp_path):
    from distributed import LocalCluster

    rundir = trained / "envelope"
    assert main(["evaluate", str(rundir), str(quick), "--out", str(tmp_path / "local"),
                 "--workers", "1"]) == 0
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                      dashboard_address=None) as cluster:
        assert main(["evaluate", str(rundir), str(quick), "--out", str(tmp_path / "dask"),
                     "--scheduler", cluster.scheduler_address]) == 0
    for name in ("predictions.csv", "metrics.csv"):
        assert (tmp_path / "local" / name).read_bytes() == (tmp_path / "dask" / name).read_bytes()


class _Planted:
    """Unpickled, it would create the file it names."""

    def __init__(self, path):
        self.path = str(path)

    def __reduce__(self):
        return (Path.touch, (Path(self.path),))


def test_a_crafted_model_file_runs_no_code(trained, quick, tmp_path, capsys):
    import pickle

    import skops.io

    planted = tmp_path / "it-ran"
    rundir = tmp_path / "rf"
    shutil.copytree(trained / "features-rf", rundir)
    (rundir / "pipeline.skops").unlink()
    (rundir / "pipeline.joblib").write_bytes(pickle.dumps(_Planted(planted)))
    assert main(["evaluate", str(rundir), str(quick), "--out", str(tmp_path / "e")]) == 1
    err = capsys.readouterr().err
    assert "a pickle, which runs code as it loads" in err and "trust-pickle" in err
    assert not planted.exists()
    skops.io.dump({"model": _Planted(planted)}, rundir / "pipeline.skops")   # skops, untrusted
    relist(rundir, "pipeline.skops")            # its sha256 listed, as the run's
    assert main(["evaluate", str(rundir), str(quick), "--out", str(tmp_path / "e")]) == 1
    assert "which a fitted feature pipeline does not; not loaded" in capsys.readouterr().err
    assert not planted.exists()
    skops.io.dump({"not": "a pipeline"}, rundir / "pipeline.skops")         # the wrong object
    relist(rundir, "pipeline.skops")
    assert main(["evaluate", str(rundir), str(quick), "--out", str(tmp_path / "e")]) == 1
    assert "holds a dict, not a fitted feature pipeline" in capsys.readouterr().err


def test_a_trusted_pickle_converts_to_the_safe_format(trained, quick, tmp_path):
    import joblib

    from diagnostics.methods.features import load_pipeline

    rundir = tmp_path / "rf"
    shutil.copytree(trained / "features-rf", rundir)
    joblib.dump(load_pipeline(rundir), rundir / "pipeline.joblib")
    (rundir / "pipeline.skops").unlink()
    assert main(["trust-pickle", str(rundir)]) == 0
    assert (rundir / "pipeline.skops").is_file() and not (rundir / "pipeline.joblib").exists()
    assert main(["evaluate", str(rundir), str(quick), "--out", str(tmp_path / "e")]) == 0


def test_adapting_a_cnn_to_unlabeled_windows_is_a_new_run_that_says_so(trained, quick,
                                                                      tmp_path, capsys):
    from diagnostics.cli import main
    adapted = tmp_path / "adapted"
    assert main(["adapt", str(trained / "cnn"), str(quick), "--split", "test",
                 "--out", str(adapted)]) == 0
    info = json.loads((adapted / "method.json").read_text())
    assert info["trained_on"]["adapted_on"]["split"] == "test"
    assert main(["evaluate", str(adapted), str(quick), "--out", str(tmp_path / "eval")]) == 0
    report = json.loads((tmp_path / "eval" / "metrics.json").read_text())
    assert report["adapted_on"]["windows"] == report["windows"]["overall"]["n"]
    plain = json.loads((trained / "cnn" / "eval" / "metrics.json").read_text())
    assert plain["adapted_on"] is None
    capsys.readouterr()
    assert main(["adapt", str(trained / "envelope"), str(quick),
                 "--out", str(tmp_path / "nothing")]) == 1
    err = capsys.readouterr().err.strip()
    assert "nothing to adapt" in err and "\n" not in err
    assert not (tmp_path / "nothing" / "method.json").exists()
