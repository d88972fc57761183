"""Reading windows from record shards: record boundaries, splits, channels, resampling,
normalization, and the streaming dataset against the in-memory reader.

The helpers at the top write tiny datasets with the record schema's columns; the
other diagnostics tests import them.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import torch
from torch.utils.data import DataLoader

from datagen.dataset import CLASSES, DatasetError, open_dataset, write_records
from datagen.dsp import SignalError, order_rate, resample, resampled_length
from diagnostics.errors import ArgumentError, WindowError
from diagnostics.models.torch_data import WindowDataset
from diagnostics.representations.windows import (WindowArray, WindowSpec, encode_labels,
                                                 load_windows, record_windows)
from tinydata import ramp_rows, simulated_row, synthetic_row, windows_of, write_shards


def window_array(root, split, **spec) -> WindowArray:
    return load_windows(root, split, WindowSpec(**spec))[0]


def stream(dataset, **loader_args) -> list[tuple[np.ndarray, int, int]]:
    items = DataLoader(dataset, batch_size=None, **loader_args) if loader_args else dataset
    return [(w.numpy(), int(y), int(i)) for w, _, y, i in items]


def test_windows_never_cross_records(tmp_path):
    root = write_shards(tmp_path, ramp_rows(5, 1000))
    X, y, meta = windows_of(root, "train", channels=["acc_bR1_y"], length=256, overlap=100)
    assert X.shape[1:] == (1, 256) and X.dtype == np.float32
    per_record = len(range(0, 1000 - 256 + 1, 156))
    assert len(X) == 5 * per_record
    for window, label, (_, row) in zip(X[:, 0], y, meta.iterrows()):
        record = int(row["record_id"][3:].split("/")[0])
        assert np.all(window // 100_000 == record)
        np.testing.assert_array_equal(window % 100_000, row["window_start"] + np.arange(256))
        assert CLASSES[label] == row["fault_type"]
    assert set(meta["record_index"]) == set(range(5))


def test_shards_of_another_tool_may_order_their_columns_freely_but_not_change_them(tmp_path):
    root = write_shards(tmp_path, ramp_rows(4, 600), n_shards=2)
    second = root / "records" / "part-00001.parquet"
    table = pq.read_table(second)
    pq.write_table(table.select(table.schema.names[::-1]), second)      # reordered: the same
    X, _, _ = windows_of(root, "train", channels=["acc_bR1_y"], length=256)
    assert len(X) == 4 * 2
    pq.write_table(table.drop(["noise_seed"]), second)                  # a column fewer
    with pytest.raises(DatasetError, match="part-00001.parquet: its columns differ"):
        windows_of(root, "train", channels=["acc_bR1_y"], length=256)


def test_split_filtering(tmp_path):
    root = write_shards(tmp_path, ramp_rows(6, 600, splits=("train", "val", "test")))
    _, _, val = windows_of(root, "val", length=200)
    assert sorted(val["record_id"].unique()) == ["run1/clean", "run4/clean"]
    assert set(val["split"]) == {"val"}
    _, _, both = windows_of(root, ["train", "test"], length=200)
    assert set(both["split"]) == {"train", "test"} and both["record_id"].nunique() == 4
    assert windows_of(root, None, length=200)[2]["record_id"].nunique() == 6
    assert WindowDataset(window_array(root, "test", length=200)).n_records == 2
    with pytest.raises(DatasetError, match="split 'validation'"):
        windows_of(root, "validation")


def test_streaming_matches_load_windows(tmp_path):
    root = write_shards(tmp_path, ramp_rows(7, 900, splits=("train", "val")),
                         rows_per_group=2, n_shards=2)
    options = dict(channels=["acc_c_x", "acc_bR1_y"], length=128, overlap=28,
                   normalization="record")
    X, y, meta = windows_of(root, "train", **options)
    array = window_array(root, "train", **options)
    plain = stream(WindowDataset(array, records_per_batch=1))
    assert len(plain) == len(X)
    for (w, label, index), x, yy, ri in zip(plain, X, y, meta["record_index"]):
        np.testing.assert_array_equal(w, x)
        assert (label, index) == (yy, ri)

    def key(items):
        return sorted((i, w.tobytes()) for w, _, i in items)

    dataset = WindowDataset(array, shuffle=True, buffer_size=5, seed=3)
    first = stream(dataset)
    assert key(first) == key(plain)
    assert [i for _, _, i in first] != [i for _, _, i in plain]
    assert [w.tobytes() for w, _, _ in stream(dataset)] == [w.tobytes() for w, _, _ in first]
    dataset.set_epoch(1)
    assert [w.tobytes() for w, _, _ in stream(dataset)] != [w.tobytes() for w, _, _ in first]
    assert key(stream(dataset, num_workers=2)) == key(plain)


def test_blocks_of_whole_records_add_up_to_load_windows(tmp_path):
    root = write_shards(tmp_path, ramp_rows(7, 900), rows_per_group=2, n_shards=2)
    options = dict(channels=["acc_c_x", "acc_bR1_y"], length=128, overlap=28)
    X, y, meta = windows_of(root, "train", **options)
    blocks = list(window_array(root, "train", **options).blocks(block_samples=2 * 128 * 20))
    assert len(blocks) > 2                      # 8 windows a record, about 20 a block
    for start, stop, block in blocks[:-1]:
        assert 20 <= len(block) < 28 and meta["record_index"][start:stop].nunique() * 8 == len(block)
    assert [b[0] for b in blocks[1:]] == [b[1] for b in blocks[:-1]]
    np.testing.assert_array_equal(np.concatenate([b[2] for b in blocks]), X)
    with pytest.raises(WindowError, match="holds a window of 1000 samples"):
        windows_of(root, "train", length=1000)


def test_worker_sharding_by_record_when_one_row_group(tmp_path):
    root = write_shards(tmp_path, ramp_rows(5, 500))
    dataset = WindowDataset(window_array(root, "train", length=100))
    batches = list(DataLoader(dataset, batch_size=4, num_workers=2))
    windows, rates, labels, index = (torch.cat(parts) for parts in zip(*batches))
    assert windows.shape[1:] == (1, 100) and labels.dtype == torch.int64
    assert set(rates.tolist()) == {25600.0}
    X, y, meta = windows_of(root, "train", length=100)
    assert sorted(index.tolist()) == sorted(meta["record_index"].tolist())
    assert sorted(windows[:, 0, 0].tolist()) == sorted(X[:, 0, 0].tolist())


def test_channel_selection_on_simulated_records(tmp_path):
    rows = [simulated_row("a/clean", "test", "inner"), simulated_row("b/clean", "test", "normal")]
    root = write_shards(tmp_path, rows)
    X, y, meta = windows_of(root, "test", length=1024)
    assert X.shape == (10, 1, 1024)
    np.testing.assert_allclose(X[0, 0], rows[0]["acc_bR1_y"][:1024], rtol=1e-6)
    assert list(y) == [1] * 5 + [0] * 5
    X2, _, _ = windows_of(root, "test", channels=["acc_c_x", "acc_bL1_y"], length=1024)
    np.testing.assert_allclose(X2[6, 0], rows[1]["acc_c_x"][1024:2048], rtol=1e-6)
    np.testing.assert_allclose(X2[6, 1], rows[1]["acc_bL1_y"][1024:2048], rtol=1e-6)
    for column in ("snr_db", "hp_speed_hz", "fault_width_mm", "bpfi_order", "run_id"):
        assert column in meta
    with pytest.raises(DatasetError, match="channel 'acc_DE'"):
        windows_of(root, "test", channels=["acc_DE"])


def test_default_channel_for_measured_data(tmp_path):
    x = np.arange(3000.0)
    root = write_shards(tmp_path, [synthetic_row("m/clean", "test", "inner",
                                                  {"acc_FE": -x, "acc_DE": x}, fs=12000.0)])
    X, _, _ = windows_of(root, "test", length=1000)
    np.testing.assert_array_equal(X[1, 0], x[1000:2000])


def test_resampling_changes_length_by_the_ratio(tmp_path):
    fs, n = 25600.0, 6400
    t = np.arange(n) / fs
    sine = np.sin(2 * np.pi * 1000.0 * t)
    out = resample(sine, fs, 12000.0)
    assert len(out) == math.ceil(n * 15 / 32)
    spectrum = np.abs(np.fft.rfft(out[200:-200] * np.hanning(len(out) - 400)))
    freqs = np.fft.rfftfreq(len(out) - 400, 1 / 12000.0)
    assert abs(freqs[np.argmax(spectrum)] - 1000.0) < 12000.0 / (len(out) - 400)
    assert len(resample(sine, 12000.0, 48000.0)) == 4 * n
    with pytest.raises(SignalError, match="cannot resample"):
        resample(sine, 25600.0, 12000.0 * math.pi)

    root = write_shards(tmp_path, [synthetic_row("s/clean", "test", "normal", {"acc_bR1_y": sine})])
    X, _, meta = windows_of(root, "test", length=500, target_fs=12000.0)
    assert len(X) == math.ceil(n * 15 / 32) // 500
    assert set(meta["window_fs"]) == {12000.0} and set(meta["record_fs"]) == {fs}


def test_order_tracking_puts_an_order_on_one_bin_at_every_speed(tmp_path):
    """A line at 7.3 orders of the HP shaft, recorded at two speeds, falls on the same
    bin of the order-tracked windows (256 samples per revolution, 2048-sample windows
    of 8 revolutions: 1/8 order per bin); the windows' rate is 256 x speed."""
    fs, rows = 25600.0, []
    for k, shaft_hz in enumerate((23.7, 51.3)):
        t = np.arange(int(fs)) / fs
        line = np.sin(2 * np.pi * 7.3 * shaft_hz * t)
        rows.append(synthetic_row(f"r{k}/clean", "test", "normal", {"acc_bR1_y": line},
                                  shaft_hz=shaft_hz))
    root = write_shards(tmp_path, rows)
    X, _, meta = windows_of(root, "test", length=2048, samples_per_rev=256.0)
    peaks = set()
    for speed, group in meta.groupby("hp_speed_hz"):
        rate = group["window_fs"].iloc[0]
        assert rate == order_rate(fs, speed, 256.0)
        assert abs(rate / (256.0 * speed) - 1) < 1e-5
        assert len(group) == math.ceil(rate) // 2048     # 1 s records
        spectrum = np.abs(np.fft.rfft(X[group.index[0], 0] * np.hanning(2048)))
        peaks.add(int(np.argmax(spectrum)))
    assert peaks == {round(7.3 * 8)}
    with pytest.raises(SignalError, match="positive shaft speed"):
        order_rate(fs, float("nan"), 256.0)
    with pytest.raises(SignalError, match="too far below fs"):
        order_rate(48000.0, 3.3, 4.0)          # 13.2 Hz: no fraction q <= 1000 near it
    with pytest.raises(ArgumentError, match="not both"):
        WindowSpec(target_fs=12000.0, samples_per_rev=256.0)


@pytest.mark.parametrize("fs, target_fs, samples_per_rev, speed_hz", [
    (25600.0, None, None, 30.0), (25600.0, 12000.0, None, 30.0), (12000.0, 48000.0, None, 30.0),
    (25600.0, None, 256.0, 23.7),
    # 261 x 49.06 Hz over 0.5 s is 6402.2 samples nominally; the rounded rate gives 6400
    (25600.0, None, 261.0, 49.06353373539049)])
def test_resampled_length_is_the_length_a_record_is_cut_from(fs, target_fs, samples_per_rev,
                                                              speed_hz):
    """What a method that sizes its window to the shortest record is told (the
    record's length at the windows' rate) is the length it is cut from."""
    n = int(fs / 2)
    rate = WindowSpec(target_fs=target_fs, samples_per_rev=samples_per_rev).window_fs(fs, speed_hz)
    spec = WindowSpec(length=resampled_length(n, fs, rate), target_fs=target_fs,
                      samples_per_rev=samples_per_rev)
    windows, starts, out_fs = record_windows(np.zeros((1, n)), fs, spec, speed_hz)
    assert out_fs == rate and len(windows) == 1
    assert len(record_windows(np.zeros((1, n - 4)), fs, spec, speed_hz)[0]) == 0


def test_highpass_drops_the_shaft_lines_and_keeps_the_band_above():
    fs = 25600.0
    t = np.arange(int(fs)) / fs
    signal = np.stack([10 * np.sin(2 * np.pi * 30 * t) + np.sin(2 * np.pi * 3000 * t)])
    windows, _, _ = record_windows(signal, fs, WindowSpec(length=2048, highpass_hz=500.0))
    middle = windows[len(windows) // 2, 0]          # away from the record's ends
    assert middle.std() == pytest.approx(1 / math.sqrt(2), rel=0.02)
    spectrum = np.abs(np.fft.rfft(middle * np.hanning(2048)))
    assert np.fft.rfftfreq(2048, 1 / fs)[np.argmax(spectrum)] == pytest.approx(3000, abs=12.5)
    with pytest.raises(WindowError, match="fs/2"):
        record_windows(signal, 1000.0, WindowSpec(length=100, highpass_hz=500.0))


def test_normalizations():
    rng = np.random.default_rng(0)
    signal = np.stack([3.0 + 2.0 * rng.standard_normal(4000), np.linspace(0, 10, 4000)])
    windows, starts, _ = record_windows(signal, 1000.0, WindowSpec(length=1000, normalization="window"))
    np.testing.assert_allclose(windows.mean(axis=-1), 0.0, atol=1e-5)
    np.testing.assert_allclose(windows.std(axis=-1), 1.0, atol=1e-5)
    windows, _, _ = record_windows(signal, 1000.0, WindowSpec(length=1000, normalization="record"))
    whole = windows.transpose(1, 0, 2).reshape(2, -1)
    np.testing.assert_allclose(whole.mean(axis=-1), 0.0, atol=1e-5)
    np.testing.assert_allclose(whole.std(axis=-1), 1.0, atol=1e-5)
    assert abs(windows[0, 1].mean()) > 1.0
    raw, _, _ = record_windows(signal, 1000.0, WindowSpec(length=1000))
    np.testing.assert_allclose(raw[2], signal[:, 2000:3000].astype(np.float32))
    constant, _, _ = record_windows(np.ones((1, 300)), 1.0, WindowSpec(length=100, normalization="window"))
    assert np.all(constant == 0)
    assert record_windows(signal, 1000.0, WindowSpec(length=5000))[0].shape == (0, 2, 5000)


def test_window_spec_rejects_bad_values():
    for bad in (dict(length=1), dict(length=100, overlap=100), dict(overlap=-1),
                dict(normalization="zscore"), dict(target_fs=0.0), dict(samples_per_rev=2.0),
                dict(highpass_hz=-5.0),
                dict(channels=["bR1_y"]),
                dict(channels=["acc_c_x", "acc_c_x"])):
        with pytest.raises(ArgumentError):
            WindowSpec(**bad)


def test_labels_and_bad_datasets(tmp_path):
    assert encode_labels(["normal", "rolling_element", "inner", "outer"]).tolist() == [0, 3, 1, 2]
    with pytest.raises(WindowError, match="fault_type 'ball'"):
        encode_labels(["ball"])
    with pytest.raises(DatasetError, match="no such folder"):
        windows_of(tmp_path / "nowhere", "test")
    bad = tmp_path / "bad"
    (bad / "records").mkdir(parents=True)
    (bad / "records" / "part-00000.parquet").write_bytes(b"not parquet at all")
    with pytest.raises(DatasetError, match="part-00000.parquet: cannot read"):
        windows_of(bad, "test")
    short = write_shards(tmp_path / "short", ramp_rows(2, 100))
    with pytest.raises(WindowError, match="holds a window of 8192 samples"):
        windows_of(short, "train")
    with pytest.raises(DatasetError, match="no records in split val"):
        windows_of(short, "val")
    table = pq.read_table(short / "records" / "part-00000.parquet").drop_columns(["fault_type"])
    pq.write_table(table, short / "records" / "part-00000.parquet")
    with pytest.raises(DatasetError, match="missing column.*fault_type"):
        windows_of(short, "train", length=50)


def test_records_list_every_record_in_record_index_order(tmp_path):
    root = write_shards(tmp_path, ramp_rows(5, 300, splits=("train", "val")), rows_per_group=1,
                        n_shards=2)
    records = window_array(root, "train", length=100).records
    assert records["record_index"].tolist() == [0, 1, 2]
    assert records["record_id"].tolist() == ["run0/clean", "run2/clean", "run4/clean"]
    assert not any(c.startswith("acc_") for c in records.columns)
    _, _, meta = windows_of(root, "train", length=100)
    firsts = meta.groupby("record_index")["record_id"].first()
    assert firsts.tolist() == records["record_id"].tolist()
    data = open_dataset(root, require_manifest=False)
    short = WindowArray(data, "train", WindowSpec(channels=("acc_bR1_y",), length=301))
    assert short.records["n_windows"].tolist() == [0, 0, 0] and len(short) == 0


def test_reads_what_the_dataset_writer_writes(tmp_path):
    rows = [simulated_row("r1/clean", "train", "inner"),
            simulated_row("r1/snr10", "train", "inner", snr_db=10.0, seed=3),
            simulated_row("r2/clean", "test", "rolling_element")]
    root = write_records(tmp_path / "ds", rows, {})
    X, y, meta = windows_of(open_dataset(root), "train", length=1024)
    assert X.shape == (10, 1, 1024) and set(y) == {CLASSES.index("inner")}
    assert meta.groupby("record_id")["snr_db"].first().to_dict() == {"r1/clean": math.inf,
                                                                     "r1/snr10": 10.0}
    np.testing.assert_array_equal(X[5, 0], np.asarray(rows[1]["acc_bR1_y"][:1024], np.float32))
    _, y_test, _ = windows_of(root, "test", length=1024)
    assert set(y_test) == {CLASSES.index("rolling_element")}


def _order_tone(speed_hz: np.ndarray, fs: float, order: float) -> np.ndarray:
    """A tone at ``order`` of a shaft whose speed trace (n,) Hz is given."""
    revs = np.concatenate([[0.0], np.cumsum((speed_hz[1:] + speed_hz[:-1]) / 2)]) / fs
    return np.sin(2 * np.pi * order * revs)


def _peak_share(window: np.ndarray, samples_per_rev: float, order: float) -> float:
    """Share of a window's spectral power within 0.5 orders of ``order``."""
    power = np.abs(np.fft.rfft(window * np.hanning(len(window)))) ** 2
    orders = np.fft.rfftfreq(len(window), 1 / samples_per_rev)
    return power[np.abs(orders - order) <= 0.5].sum() / power.sum()


def test_a_tachometer_trace_keeps_an_order_on_its_bin_while_the_speed_ramps(tmp_path):
    fs, n, order, spr = 25600.0, 25600, 40.0, 256
    speed = np.linspace(27.0, 33.0, n)               # +-10 % about the 30 Hz mean
    tone = _order_tone(speed, fs, order)
    rows = [synthetic_row("ramp/clean", "train", "normal", {"acc_bR1_y": tone},
                          shaft_hz=float(speed.mean()), tacho_hz=speed.astype(np.float32)),
            synthetic_row("flat/clean", "train", "normal", {"acc_bR1_y": tone},
                          shaft_hz=float(speed.mean()))]
    root = write_shards(tmp_path / "d", rows)
    X, _, meta = windows_of(root, "train", length=4096, samples_per_rev=spr)
    tracked = X[meta["record_id"] == "ramp/clean"]
    untracked = X[meta["record_id"] == "flat/clean"]
    assert len(tracked) == len(untracked) > 0          # the count follows the mean speed
    tracked_share = [_peak_share(w[0], spr, order) for w in tracked]
    untracked_share = [_peak_share(w[0], spr, order) for w in untracked]
    assert min(tracked_share) > 0.95, tracked_share
    assert max(untracked_share) < 0.6, untracked_share


def test_a_split_ending_in_a_record_too_short_for_a_window_reads_in_blocks(tmp_path):
    rows = ramp_rows(3, 4096)
    rows.append(synthetic_row("short/clean", "train", "normal",
                              {"acc_bR1_y": np.zeros(100), "acc_c_x": np.zeros(100)}))
    root = write_shards(tmp_path / "d", rows)
    X, _, _ = load_windows(root, "train", WindowSpec(length=2048))
    blocks = list(X.blocks(2048))
    assert sum(len(block) for _, _, block in blocks) == len(X) == 6


def test_chain_augmentation_draws_a_chain_per_record_and_epoch_reproducibly(tmp_path):
    from datagen.dsp.measurement import ChainRanges
    rng = np.random.default_rng(3)
    rows = [synthetic_row(f"run{i}/clean", "train", "normal",
                          {"acc_bR1_y": rng.standard_normal(4096)}) for i in range(3)]
    root = write_shards(tmp_path / "d", rows)
    X, _, _ = load_windows(root, "train", WindowSpec(length=1024))
    ranges = ChainRanges(resonances=1, gain_db=(-6.0, 6.0))

    def epoch_windows(data, epoch):
        data.set_epoch(epoch)
        return torch.stack([item[0] for item in data])

    plain = epoch_windows(WindowDataset(X), 0)
    augmented = WindowDataset(X, seed=7, chains=ranges)
    first, again = epoch_windows(augmented, 0), epoch_windows(augmented, 0)
    second = epoch_windows(augmented, 1)
    assert torch.equal(first, again)                      # seeded by seed, epoch, record
    assert not torch.allclose(first, plain, atol=1e-3)    # a chain went through
    assert not torch.allclose(first, second, atol=1e-3)   # a new one each epoch
    assert torch.equal(epoch_windows(WindowDataset(X), 1), plain)   # stored: untouched


def test_every_split_at_once_reads_each_record_once(tmp_path):
    root = write_shards(tmp_path / "d", ramp_rows(6, 2048, splits=("train", "val", "test")),
                        rows_per_group=1)
    X, _, meta = load_windows(root, None, WindowSpec(length=2048))
    assert len(X.records) == 6 and [u.count for u in X.units] == [1] * 6
    assert np.asarray(X)[:, 0, 0].tolist() == [i * 100_000 for i in range(6)]
