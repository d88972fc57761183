"""Edited run folders are refused, each in one line naming the file: a file whose
sha256 is not the one method.json lists, and, where the list was edited to match,
classes, channels, windows or widths that do not fit the weights, a forest's labels
out of range, a pipeline file that decodes to gigabytes; trust-pickle on a damaged
pickle, or over a pipeline.skops, changes nothing."""
from __future__ import annotations

import json
from pathlib import Path
import shutil
import struct
import zipfile

import numpy as np
import pytest

from diagnostics.cli import main
from diagnostics.runfolder import relist

pytestmark = pytest.mark.slow


def _copy(trained, tmp_path, name) -> Path:
    rundir = tmp_path / name
    shutil.copytree(trained / name, rundir, ignore=shutil.ignore_patterns("eval*"))
    return rundir


def _edit_json(path: Path, edit, listed: bool = True) -> None:
    """Edit a run's JSON file, and (listed) its sha256 in method.json to match, as a
    user who knows the format would."""
    info = json.loads(path.read_text())
    edit(info)
    path.write_text(json.dumps(info))
    if listed and path.name != "method.json":
        relist(path.parent, path.name)


def _refused(argv, capsys, needle, code=1) -> None:
    assert main([str(a) for a in argv]) == code
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err


def _evaluate(rundir, quick, tmp_path):
    return ["evaluate", rundir, quick, "--out", tmp_path / "out"]


@pytest.mark.parametrize("file, edit, listed, needle", [
    ("model.json", lambda i: i.update(classes=["normal", "outer", "inner", "rolling_element"]),
     False, "model.json: not the file this run saved (its sha256 differs"),
    ("model.json", lambda i: i.update(classes=["normal", "outer", "inner", "rolling_element"]),
     True, "model.json: classes = ['normal', 'outer', 'inner', 'rolling_element'] for 4 "
           "outputs: this package scores normal, inner, outer, rolling_element"),
    ("model.json", lambda i: i.update(classes=["ok", "a", "b", "c"]), True, "classes = ['ok'"),
    ("model.json", lambda i: i.update(classes=["normal", "inner"]), True, "classes = ['normal', "
                                                                           "'inner'] for 4"),
    ("method.json", lambda i: i["window"].update(channels="acc_bR1_y"), True,
     "method.json: window.channels = acc_bR1_y: expected a list of channel names"),
    ("method.json", lambda i: i.update(classes=["normal", "inner"]), True,
     "method.json: classes = ['normal', 'inner']: this package scores"),
    ("method.json", lambda i: i["window"].update(length=4096), True,
     "model.json: window = {'channels': ['acc_bR1_y'], 'length': 8192"),
    ("model.json", lambda i: i["window"].update(channels=["acc_bR1_y", "acc_c_y"]), True,
     "model.json: window = "),
    ("model.json", lambda i: i["architecture"].update(widths=[20000] * 5), True,
     "model.json: model.widths = [20000, 20000, 20000, 20000, 20000], hidden = 100: about "
     "4.8e+09 weights (19.2 GB), more than the 5e+07"),
    ("method.json", lambda i: i["files"].update({"model.pt": "0" * 64}), True,
     "model.pt: not the file this run saved"),
    ("method.json", lambda i: i.update(files="model.pt"), True,
     "method.json: files = model.pt: expected a table of file names and their sha256"),
    ("method.json", lambda i: i.update(files={}), True,
     "method.json: files does not list model.json, model.pt, which the cnn method reads"),
    ("method.json", lambda i: i["files"].pop("model.json"), True,
     "method.json: files does not list model.json, which the cnn method reads"),
])
def test_an_edited_cnn_run_is_refused(trained, quick, tmp_path, capsys, file, edit, listed,
                                      needle):
    rundir = _copy(trained, tmp_path, "cnn")
    _edit_json(rundir / file, edit, listed)
    _refused(_evaluate(rundir, quick, tmp_path), capsys, needle)
    _refused(["predict", rundir, quick, "--out", tmp_path / "p.csv"], capsys, needle)
    assert not (tmp_path / "out").exists() and not (tmp_path / "p.csv").exists()


def test_a_window_that_the_weights_cannot_read_is_refused(trained, quick, tmp_path, capsys):
    """Both files edited alike, their hashes too: the network still has one input."""
    rundir = _copy(trained, tmp_path, "cnn")
    two = ["acc_bR1_y", "acc_c_y"]
    _edit_json(rundir / "model.json", lambda i: i["window"].update(channels=two))
    _edit_json(rundir / "method.json", lambda i: i["window"].update(channels=two))
    _refused(_evaluate(rundir, quick, tmp_path), capsys,
             "model.json: a network of 1 input channel(s) for a window of 2")


def test_a_cnn_too_large_to_build_is_refused_before_training(quick, tmp_path, capsys):
    (tmp_path / "big.toml").write_text("[train.model]\nwidths = [20000, 20000, 20000]\n")
    _refused(["train", quick, "--method", "cnn", "--out", tmp_path / "run", "--config",
              tmp_path / "big.toml"], capsys, "weights", code=2)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["big.toml"]


def test_a_forest_of_labels_out_of_range_is_refused(trained, quick, tmp_path, capsys):
    import skops.io

    from diagnostics.methods.features import load_pipeline
    rundir = _copy(trained, tmp_path, "features-rf")
    pipeline = load_pipeline(rundir)
    pipeline[-1].classes_ = np.array([0, 1, 2, 9])
    (rundir / "pipeline.skops").write_bytes(skops.io.dumps(pipeline))
    _refused(_evaluate(rundir, quick, tmp_path), capsys, "pipeline.skops: not the file this "
                                                         "run saved")
    relist(rundir, "pipeline.skops")
    _refused(_evaluate(rundir, quick, tmp_path), capsys,
             "pipeline.skops: the classifier's classes_ = [0 1 2 9]: expected ascending "
             "distinct labels 0 to 3 (normal, inner, outer, rolling_element)")


def test_a_forest_of_permuted_classes_is_refused_whatever_its_hash(trained, quick, tmp_path,
                                                                   capsys):
    """classes_ permuted and method.json's sha256 fixed to match: each score would be read
    as another class's, so it is refused."""
    import skops.io

    from diagnostics.methods.features import load_pipeline
    rundir = _copy(trained, tmp_path, "features-rf")
    pipeline = load_pipeline(rundir)
    pipeline[-1].classes_ = pipeline[-1].classes_[[1, 0, 2, 3]]
    (rundir / "pipeline.skops").write_bytes(skops.io.dumps(pipeline))
    relist(rundir, "pipeline.skops")
    _refused(_evaluate(rundir, quick, tmp_path), capsys,
             "pipeline.skops: the classifier's classes_ = [1 0 2 3]: expected ascending")


def _declare(path: Path, member: str, size: int) -> None:
    """Make a zip's central directory declare ``size`` bytes for ``member``."""
    data = bytearray(path.read_bytes())
    start = 0
    while True:
        at = data.index(b"PK\x01\x02", start)
        length = struct.unpack_from("<H", data, at + 28)[0]
        if data[at + 46:at + 46 + length].decode() == member:
            struct.pack_into("<I", data, at + 24, size)
            break
        start = at + 4
    path.write_bytes(bytes(data))


@pytest.mark.parametrize("how, needle", [
    ("declared", "pipeline.skops: decodes to 3000"),
    ("inflated", "pipeline.skops: its schema.json decodes to 100000000 bytes, above the limit"),
    ("deep", "pipeline.skops: unreadable (ValueError: nested 100000 levels deep")])
def test_a_pipeline_file_that_inflates_is_refused_before_skops_reads_it(
        trained, quick, tmp_path, capsys, monkeypatch, how, needle):
    import skops.io
    rundir = _copy(trained, tmp_path, "features-rf")
    path = rundir / "pipeline.skops"
    with zipfile.ZipFile(path) as archive:
        members = {info.filename: archive.read(info) for info in archive.infolist()}
    members["schema.json"] = {"declared": members["schema.json"], "inflated": b" " * 100_000_000,
                              "deep": b"[" * 100_000 + b"]" * 100_000}[how]
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in members.items():
            archive.writestr(name, data)
    if how == "declared":
        _declare(path, "schema.json", 3_000_000_000)
    assert path.stat().st_size < 20_000_000
    relist(rundir, "pipeline.skops")
    monkeypatch.setattr(skops.io, "load", lambda *a, **k: pytest.fail("skops read it"))
    monkeypatch.setattr(skops.io, "get_untrusted_types",
                        lambda *a, **k: pytest.fail("skops read it"))
    _refused(_evaluate(rundir, quick, tmp_path), capsys, needle)


@pytest.mark.parametrize("content", [b"", b"\x80\x04random bytes, not a pickle"])
def test_trust_pickle_on_a_damaged_pickle_is_one_line(trained, tmp_path, capsys, content):
    rundir = _copy(trained, tmp_path, "features-rf")
    (rundir / "pipeline.skops").unlink()
    (rundir / "pipeline.joblib").write_bytes(content)
    before = {p.name: p.read_bytes() for p in rundir.iterdir()}
    _refused(["trust-pickle", rundir], capsys, "pipeline.joblib: not a readable pickle (")
    assert {p.name: p.read_bytes() for p in rundir.iterdir()} == before


def test_trust_pickle_never_replaces_a_pipeline(trained, tmp_path, capsys):
    import joblib

    from diagnostics.methods.features import load_pipeline
    rundir = _copy(trained, tmp_path, "features-rf")
    joblib.dump(load_pipeline(rundir), rundir / "pipeline.joblib")
    before = {p.name: p.read_bytes() for p in rundir.iterdir()}
    _refused(["trust-pickle", rundir], capsys, "pipeline.skops: exists already; not replaced")
    assert {p.name: p.read_bytes() for p in rundir.iterdir()} == before


def test_a_pipeline_saved_before_the_transformers_moved_still_loads(trained, quick, tmp_path):
    """A forest saved when its feature transformers were diagnostics.features (the
    module its pipeline.skops names their types by) predicts as it did, and that name
    is bound only while the pipeline is read."""
    import sys

    from diagnostics.methods.features import FEATURES_MODULE, FORMER_FEATURES_MODULE
    from diagnostics.representations import window_features
    assert FEATURES_MODULE == window_features.__name__
    rundir = _copy(trained, tmp_path, "features-rf")
    path = rundir / "pipeline.skops"
    with zipfile.ZipFile(path) as archive:
        members = {info.filename: archive.read(info) for info in archive.infolist()}
    schema = members["schema.json"].decode()
    assert f'"{FEATURES_MODULE}"' in schema
    members["schema.json"] = schema.replace(f'"{FEATURES_MODULE}"',
                                            f'"{FORMER_FEATURES_MODULE}"').encode()
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in members.items():
            archive.writestr(name, data)
    relist(rundir, "pipeline.skops")
    assert main([str(a) for a in _evaluate(rundir, quick, tmp_path)]) == 0
    assert FORMER_FEATURES_MODULE not in sys.modules
    now = (tmp_path / "out" / "predictions.csv").read_text()
    assert now == (trained / "features-rf" / "eval" / "predictions.csv").read_text()
