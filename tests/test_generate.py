"""Generation: the record contract, determinism across workers and Dask, resume
after SIGKILL, and the CLI's handling of bad input."""
import argparse
import json
import os
import math
import shutil
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.dataset as ds
import pytest

import datagen
from datagen.cli import dataset as cli_dataset, main as cli
from datagen.dataset import (JOURNAL, channel_names, open_dataset, read_records, read_runs,
                             record_schema, verify)
from datagen.generation.generator import GenerationError, generate
from datagen.physics.noise import noisy_channels, signal_power


pytestmark = pytest.mark.slow   # the tests here generate sweeps

REPO = Path(__file__).resolve().parent.parent

TINY = """
seed = 11
[base]
simulation.duration_s = 0.1
simulation.settle_s = 0.02
simulation.fs_hz = 12800.0
[sweep.random]
"fault.phase_deg" = { uniform = [0.0, 360.0] }
[[sweep.group]]
name = "normal"
realizations = 2
grid = { "fault.type" = "normal" }
[[sweep.group]]
name = "inner"
grid = { "fault.type" = "inner", "fault.width_mm" = [0.5, 1.0] }
[[sweep.group]]
name = "ball"
grid = { "fault.type" = "rolling_element", "fault.width_mm" = 1.0, "fault.location" = "support_left" }
[noise]
kinds = ["white", "pink"]
snr_db = [10.0]
[split]
train = 0.5
val = 0.25
test = 0.25
[output]
max_shard_mb = 0.2
"""

# 16 runs of 1 s, one per shard: slow enough to be killed half-way.
LONG = """
seed = 3
[base]
simulation.duration_s = 1.0
simulation.settle_s = 0.02
[sweep.grid]
"operating.hp_speed_hz" = [20.0, 22.0, 24.0, 26.0, 28.0, 30.0, 32.0, 34.0,
                           36.0, 38.0, 40.0, 42.0, 44.0, 46.0, 48.0, 50.0]
"fault.width_mm" = [0.3]     # not in name order: runs.parquet keeps the file's order
[noise]
kinds = ["white"]
snr_db = [0.0]
[output]
max_shard_mb = 0.5
"""


def _files(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file()}


@pytest.fixture(scope="module")
def tiny_config(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("cfg") / "tiny.toml"
    path.write_text(TINY)
    return path


@pytest.fixture(scope="module")
def local(tiny_config, tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("gen") / "local"
    generate(tiny_config, root, workers=1, progress=False)
    return root


def test_layout_and_manifest(local):
    manifest = open_dataset(local).manifest
    assert manifest["package_version"] == datagen.__version__ and manifest["seed"] == 11
    assert manifest["config"] == {**tomllib.loads(TINY), "seed": 11}
    assert manifest["counts"]["runs"] == 5 and manifest["counts"]["records"] == 15
    assert manifest["counts"]["shards"] == 3 == len(manifest["shards"])
    assert [s["rows"] for s in manifest["shards"]] == [6, 6, 3]
    assert sorted(_files(local)) == ["manifest.json", "records/part-00000.parquet",
                                     "records/part-00001.parquet", "records/part-00002.parquet",
                                     "runs.parquet"]
    assert verify(local) == []


def test_records_follow_the_contract(local):
    meta = read_records(local)
    assert set(meta["fault_type"]) == {"normal", "inner", "rolling_element"}
    assert set(meta["fault_location"]) == {"support_right", "support_left"}
    assert meta["record_id"].is_unique
    assert (meta.groupby("run_id")["split"].nunique() == 1).all()
    assert meta.groupby("run_id").size().eq(3).all()
    clean = meta[meta["noise_kind"] == "none"]
    assert (clean["snr_db"] == math.inf).all() and (clean["noise_seed"] == 0).all()
    noisy = meta[meta["noise_kind"] != "none"]
    assert (noisy["snr_db"] == 10.0).all() and noisy["noise_seed"].is_unique
    normal = meta[meta["fault_type"] == "normal"]
    assert (normal["fault_width_mm"] == 0).all() and (normal["bpfi_order"] > 4.9).all()
    assert (meta["n_samples"] == 1280).all() and (meta["fs"] == 12800.0).all()
    runs = read_runs(local)
    assert len(runs) == 5 and runs["run_id"].is_unique
    assert dict(zip(runs["run_id"], runs["split"])) == dict(zip(meta["run_id"], meta["split"]))
    assert channel_names(local) == ["acc_bR1_x", "acc_bR1_y", "acc_bL1_x", "acc_bL1_y",
                                    "acc_c_x", "acc_c_y"]


def test_noise_is_at_the_stated_snr_and_reproducible(local):
    channels = channel_names(local)
    records = read_records(local, columns=["run_id", "noise_kind", "snr_db", "noise_seed",
                                           *channels])
    params = read_runs(local).set_index("run_id")
    run_id = records["run_id"].iloc[0]
    rows = records[records["run_id"] == run_id].set_index("noise_kind")
    overrides = {k: v for k, v in params.loc[run_id].items() if "." in k}
    sim = datagen.simulate(None, overrides)
    for name in channels:
        np.testing.assert_array_equal(rows.loc["none", name], sim.channels[name].astype(np.float32))
    # The noise is added to the stored (float32) clean signal, as a noise_at_read
    # reader adds it.
    clean = {name: x.astype(np.float32) for name, x in sim.channels.items()}
    for kind in ("white", "pink"):
        again = noisy_channels(clean, 10.0, kind, int(rows.loc[kind, "noise_seed"]))
        for name in channels:
            stored = rows.loc[kind, name].astype(np.float64)
            np.testing.assert_array_equal(rows.loc[kind, name], again[name].astype(np.float32))
            snr = 10 * math.log10(signal_power(rows.loc["none", name])
                                  / signal_power(stored - rows.loc["none", name]))
            assert snr == pytest.approx(10.0, abs=0.01)


def test_read_back_with_pandas_and_pyarrow_dataset(local):
    shard = pd.read_parquet(local / "records" / "part-00000.parquet")
    assert len(shard) == 6 and shard["acc_c_y"].iloc[0].dtype == np.float32
    table = ds.dataset(str(local / "records"), format="parquet").to_table()
    assert table.num_rows == 15
    assert table.schema.equals(record_schema(channel_names(local)), check_metadata=True)
    assert table.schema.field("acc_bR1_y").metadata == {b"unit": b"m/s^2"}


def test_two_workers_give_the_same_bytes(local, tiny_config, tmp_path):
    generate(tiny_config, tmp_path / "two", workers=2, progress=False)
    assert _files(tmp_path / "two") == _files(local)


def test_a_dask_cluster_gives_the_same_bytes(local, tiny_config, tmp_path):
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        generate(tiny_config, tmp_path / "dask", scheduler=cluster.scheduler_address,
                 progress=False)
    assert _files(tmp_path / "dask") == _files(local)


def test_a_killed_generation_resumes_without_duplicates_or_gaps(tmp_path):
    config = tmp_path / "long.toml"
    config.write_text(LONG)
    reference = tmp_path / "reference"
    generate(config, reference, workers=1, progress=False)
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "datagen.cli", "generate", str(config),
                             "--out", str(out), "--workers", "1", "--no-progress"], cwd=REPO,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    while not list((out / "records").glob("*.parquet")) and time.monotonic() < deadline:
        time.sleep(0.002)
    proc.kill()
    proc.wait()
    assert not (out / "manifest.json").exists(), "the generation finished before it was killed"
    assert (out / JOURNAL).is_file()
    (out / "records" / "part-00015.parquet").write_bytes(b"half a shard")
    (out / "records" / "part-00014.parquet.tmp").write_bytes(b"junk")
    with pytest.raises(GenerationError, match="another config or seed"):
        generate(config, out, resume=True, seed=4, progress=False)
    with pytest.raises(GenerationError, match="seed 3, not 4"):
        generate(None, out, resume=True, seed=4, progress=False)
    journal = (out / JOURNAL).read_text()
    header, rest = journal.split("\n", 1)
    (out / JOURNAL).write_text(json.dumps({**json.loads(header), "model_digest": "older"})
                               + "\n" + rest)
    with pytest.raises(GenerationError, match="other model defaults"):
        generate(None, out, resume=True, progress=False)
    (out / JOURNAL).write_text(journal)
    generate(None, out, resume=True, workers=1, progress=False)
    assert _files(out) == _files(reference)
    assert verify(out) == []
    assert generate(config, out, resume=True, progress=False)["counts"]["records"] == 32


def _cli(argv, capsys):
    code = cli.main(argv)
    captured = capsys.readouterr()
    return code, captured.out, captured.err.strip()


def test_bad_input_gives_one_line_and_writes_nothing(tiny_config, tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(TINY.replace("snr_db = [10.0]", "snr_db = [10.0]\ncolour = 'pink'"))
    out = tmp_path / "out"
    code, _, err = _cli(["generate", str(bad), "--out", str(out)], capsys)
    assert code == 2 and "\n" not in err and "unknown key noise.colour" in err
    assert not out.exists()

    code, _, err = _cli(["generate", str(tiny_config), "--out", str(out), "--no-progress",
                         "--scheduler", "tcp://127.0.0.1:1", "--connect-timeout", "0.5"], capsys)
    assert code == 1 and "\n" not in err and "cannot reach the Dask scheduler" in err
    assert not out.exists()

    out.mkdir()
    (out / "keep.txt").write_text("mine")
    for flags in ([], ["--overwrite"], ["--resume"]):
        code, _, err = _cli(["generate", str(tiny_config), "--out", str(out), *flags], capsys)
        assert code == 1 and "\n" not in err and str(out) in err
    assert [p.name for p in out.iterdir()] == ["keep.txt"]


def test_an_existing_dataset_needs_resume_or_overwrite(local, tiny_config, tmp_path, capsys):
    root = tmp_path / "again"
    shutil.copytree(local, root)
    before = _files(root)
    code, _, err = _cli(["generate", str(tiny_config), "--out", str(root)], capsys)
    assert code == 1 and "not empty; pass --resume" in err and _files(root) == before
    code, out, _ = _cli(["generate", str(tiny_config), "--out", str(root), "--overwrite",
                         "--seed", "12", "--workers", "1", "--no-progress"], capsys)
    assert code == 0 and "5 runs, 15 records in 3 shards" in out
    assert open_dataset(root).manifest["seed"] == 12
    assert _files(root)["runs.parquet"] != before["runs.parquet"]
    fresh = tmp_path / "fresh"            # --resume with nothing to resume says so, then starts
    code, out, err = _cli(["generate", str(tiny_config), "--out", str(fresh), "--resume",
                           "--workers", "1", "--no-progress"], capsys)
    assert code == 0 and "nothing to resume" in err and "5 runs, 15 records" in out
    assert _files(fresh) == _files(local)


def test_a_sweep_that_leaves_a_split_empty_says_so(tmp_path, capsys):
    config = tmp_path / "one.toml"
    config.write_text("seed = 1\n[base]\nsimulation.duration_s = 0.05\n")
    code, out, err = _cli(["generate", str(config), "--out", str(tmp_path / "one"),
                           "--no-progress"], capsys)
    assert code == 0 and "1 run, 1 record in 1 shard" in out
    assert "no record in split val, test" in err


def test_info_and_verify_through_the_subparsers(local, capsys):
    parser = argparse.ArgumentParser()
    cli_dataset.add_commands(parser.add_subparsers())
    args = parser.parse_args(["info", str(local)])
    args.func(args)
    text = capsys.readouterr().out
    assert "5 runs, 15 records, 3 shards" in text
    assert "  rolling_element: 3" in text and "  support_left: 3" in text
    assert "  inner 0.5 x 2.5 mm: 3" in text and "  white +10 dB: 5" in text
    args = parser.parse_args(["verify", str(local)])
    args.func(args)
    assert "ok" in capsys.readouterr().out


def test_a_diverging_run_is_named_in_one_line(tmp_path, capsys):
    config = tmp_path / "diverge.toml"
    config.write_text("[base]\nsimulation.duration_s = 0.02\nsimulation.settle_s = 0.0\n"
                      "simulation.fs_hz = 12800.0\nsimulation.max_displacement_m = 1e-6\n")
    code, _, err = _cli(["generate", str(config), "--out", str(tmp_path / "out"), "--workers", "1",
                         "--no-progress"], capsys)
    assert code == 1 and "\n" not in err
    assert "run 0 (run_id" in err and "simulation diverged" in err
    assert not (tmp_path / "out" / "manifest.json").exists()


def test_an_overwrite_that_fails_puts_back_the_dataset_it_replaces(local, tmp_path, capsys):
    root = tmp_path / "kept"
    shutil.copytree(local, root)
    before = _files(root)
    diverge = tmp_path / "diverge.toml"
    diverge.write_text("[base]\nsimulation.duration_s = 0.02\nsimulation.settle_s = 0.0\n"
                       "simulation.fs_hz = 12800.0\nsimulation.max_displacement_m = 1e-6\n")
    code, _, err = _cli(["generate", str(diverge), "--out", str(root), "--overwrite",
                         "--workers", "1", "--no-progress"], capsys)
    assert code == 1 and "simulation diverged" in err and "\n" not in err
    assert _files(root) == before and not (root / ".previous").exists()


def test_a_resumed_overwrite_that_fails_puts_back_the_dataset_it_replaces(local, tmp_path,
                                                                          monkeypatch):
    """--overwrite, interrupted after its first shard, then --resume with a run that
    cannot be simulated: the dataset set aside by the overwrite comes back."""
    import datagen.generation.generator as generate_module

    root = tmp_path / "kept"
    shutil.copytree(local, root)
    before = _files(root)
    config = json.loads((local / "manifest.json").read_text())["config"]
    collect = generate_module._collect

    def first_shard_then_interrupt(root_, results, *args):
        collect(root_, [next(iter(results))], *args)
        raise KeyboardInterrupt
    monkeypatch.setattr(generate_module, "_collect", first_shard_then_interrupt)
    with pytest.raises(KeyboardInterrupt):
        generate(config, root, workers=1, overwrite=True, progress=False)
    monkeypatch.setattr(generate_module, "_collect", collect)

    def diverge(job):
        raise generate_module.RunFailed(f"run {job.runs[0].index}: simulation diverged")
    monkeypatch.setattr(generate_module, "build_shard", diverge)
    with pytest.raises(generate_module.RunFailed):
        generate(None, root, workers=1, resume=True, progress=False)
    assert _files(root) == before and not (root / ".previous").exists()


def test_a_terminated_overwrite_keeps_the_dataset_aside_for_resume(local, tiny_config,
                                                                    tmp_path, monkeypatch,
                                                                    capsys):
    """SIGTERM stops the work as Ctrl-C does (exit 143): the dataset being replaced
    waits in .previous and the journal stays for --resume."""
    import os
    import signal
    import time

    import datagen.generation.generator as generate_module

    root = tmp_path / "kept"
    shutil.copytree(local, root)
    before = _files(root)

    def terminate(*args):
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(10)
        pytest.fail("SIGTERM did not stop the generation")
    monkeypatch.setattr(generate_module, "_collect", terminate)
    code, _, err = _cli(["generate", str(tiny_config), "--out", str(root), "--overwrite",
                         "--workers", "1", "--no-progress"], capsys)
    assert code == 143 and err.endswith("datagen: terminated")
    assert _files(root / ".previous") == before and (root / "journal.jsonl").is_file()
    assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL


def _exit(shared, code):
    os._exit(code)


def test_a_dead_worker_process_is_one_error():
    from datagen.generation.executors import WorkerDied, run_jobs

    with pytest.raises(WorkerDied, match="a worker process died"):
        list(run_jobs(_exit, [3, 3], workers=2))


def _square(offset, x):
    return offset + x * x


@pytest.mark.parametrize("ordered", [True, False])
def test_jobs_run_in_processes_with_a_shared_object_in_order_or_as_they_finish(ordered):
    from datagen.generation.executors import run_jobs

    results = list(run_jobs(_square, range(20), shared=100, workers=2, ordered=ordered))
    expected = [100 + x * x for x in range(20)]
    assert results == expected if ordered else sorted(results) == expected


def _unfinished(local: Path, out: Path) -> Path:
    """A copy of a dataset made to look like a generation killed after its shards were
    written: the journal instead of the manifest."""
    shutil.copytree(local, out)
    manifest = json.loads((out / "manifest.json").read_text())
    (out / "manifest.json").unlink()
    (out / "runs.parquet").unlink()
    header = {"config": manifest["config"], "schema_version": manifest["schema_version"],
              "model_digest": datagen.generation.generator.model_digest()}
    (out / JOURNAL).write_text("\n".join([json.dumps(header)] + [
        json.dumps(s, sort_keys=True) for s in manifest["shards"]]) + "\n")
    return out


@pytest.mark.parametrize("damage, needle", [
    (lambda j: "[1, 2]\n", "line 1 is not the generation's header"),
    (lambda j: json.dumps({"schema_version": 3}) + "\n", "holds no config"),
    (lambda j: j.split("\n")[0] + "\n{not json\n" + "\n".join(j.split("\n")[1:]),
     "line 2 is not JSON"),
    (lambda j: j.replace('"records/part-00000.parquet"', '"../x.parquet"'),
     "is not a shard of the dataset"),
    (lambda j: json.dumps({"config": {"seed": "x"}, "schema_version": 3}) + "\n",
     "its config is not valid"),
])
def test_a_damaged_journal_is_named_and_resume_says_how_to_start_again(local, tmp_path, capsys,
                                                                       damage, needle):
    out = _unfinished(local, tmp_path / "killed")
    journal = out / JOURNAL
    journal.write_text(damage(journal.read_text()))
    code, _, err = _cli(["generate", "--out", str(out), "--resume", "--no-progress"], capsys)
    assert code == 1 and "\n" not in err and needle in err and "--overwrite" in err
    assert not (tmp_path / "x.parquet").exists()


def test_the_journal_is_read_line_by_line_within_its_bounds(local, tmp_path, capsys,
                                                            monkeypatch):
    """A line past MAX_LINE_BYTES, more than MAX_LINES lines, a FIFO: one line each,
    without reading it whole (or at all, for the FIFO); a last line torn by a kill is
    dropped, a complete line that is not JSON is not."""
    from datagen.dataset import journal
    out = _unfinished(local, tmp_path / "killed")
    path = out / JOURNAL
    text = path.read_text()
    header, entries = journal.read(out)
    assert len(entries) == 3
    path.write_text(text + text.splitlines()[1][:40])           # torn: no newline
    assert journal.read(out) == (header, entries)
    path.write_text(text + "{half a line\n")
    with pytest.raises(journal.JournalError, match="line 5 is not JSON"):
        journal.read(out)
    monkeypatch.setattr(journal, "MAX_LINE_BYTES", 1000)
    path.write_text(text + json.dumps({**entries[0], "pad": "x" * 5000}) + "\n")
    with pytest.raises(journal.JournalError, match="line 5 is longer than 1000 bytes"):
        journal.read(out)
    monkeypatch.setattr(journal, "MAX_LINE_BYTES", 1 << 20)
    monkeypatch.setattr(journal, "MAX_LINES", 3)
    path.write_text(text)
    code, _, err = _cli(["generate", "--out", str(out), "--resume", "--no-progress"], capsys)
    assert code == 1 and "\n" not in err and "more than 3 lines" in err and "--overwrite" in err
    path.unlink()
    os.mkfifo(path)
    with pytest.raises(journal.JournalError, match="unreadable \\(not a regular file\\)"):
        journal.read(out)


def test_a_damaged_manifest_is_named_on_resume(local, tmp_path, capsys):
    out = tmp_path / "done"
    shutil.copytree(local, out)
    (out / "manifest.json").write_text((local / "manifest.json").read_text()[:100])
    code, _, err = _cli(["generate", "--out", str(out), "--resume", "--no-progress"], capsys)
    assert code == 1 and "\n" not in err and "manifest.json: unreadable" in err


def test_resume_and_overwrite_never_reach_through_a_link_out_of_the_folder(local, tmp_path,
                                                                           capsys):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "part-00099.parquet").write_bytes(b"not the dataset's")
    (elsewhere / "mine.txt").write_text("keep me")
    out = _unfinished(local, tmp_path / "killed")
    shutil.rmtree(out / "records")
    (out / "records").symlink_to(elsewhere, target_is_directory=True)
    code, _, err = _cli(["generate", "--out", str(out), "--resume", "--no-progress"], capsys)
    assert code == 1 and "a symbolic link, not the dataset's own folder" in err
    assert sorted(p.name for p in elsewhere.iterdir()) == ["mine.txt", "part-00099.parquet"]
    config = tmp_path / "tiny.toml"
    config.write_text(TINY)
    generate(config, out, overwrite=True, workers=1, progress=False)
    assert sorted(p.name for p in elsewhere.iterdir()) == ["mine.txt", "part-00099.parquet"]
    assert verify(out) == [] and not (out / "records").is_symlink()


def test_a_scheduler_address_that_answers_garbage_is_one_line(tiny_config, tmp_path):
    import socket
    import threading

    server = socket.create_server(("127.0.0.1", 0))

    def answer_garbage():
        while True:
            try:
                peer, _ = server.accept()
            except OSError:
                return
            with peer:
                peer.sendall(b"\xff" * 64 + b"HTTP/1.1 200 OK\r\n\r\n" * 10)

    threading.Thread(target=answer_garbage, daemon=True).start()
    try:
        proc = subprocess.run([sys.executable, "-m", "datagen.cli", "generate", str(tiny_config),
                               "--out", str(tmp_path / "out"), "--scheduler",
                               f"tcp://127.0.0.1:{server.getsockname()[1]}",
                               "--connect-timeout", "3"], capture_output=True, text=True,
                              timeout=60)
    finally:
        server.close()
    assert proc.returncode == 1
    assert proc.stderr.strip().count("\n") == 0 and "cannot reach the Dask scheduler" in proc.stderr
    assert not (tmp_path / "out").exists()
