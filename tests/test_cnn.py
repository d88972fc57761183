"""The WDCNN: shapes, a short training run on an easy problem, determinism,
checkpoints, augmentation and training from streamed shards."""
from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from torch.utils.data import DataLoader

from diagnostics.models.wdcnn import (Augment, CheckpointError, CNNConfig, TrainConfig, WDCNN,
                             load_checkpoint, predict_iterable, predict_proba, save_checkpoint,
                             train_cnn)
from diagnostics.models.torch_data import WindowDataset, array_loader
from diagnostics.representations.windows import WindowSpec, load_windows
from tinydata import synthetic_row, write_shards

FS = 25600.0


def loader(X, y, batch_size, shuffle=False):
    return array_loader(X, FS, y, batch_size, shuffle=shuffle)

SMALL = CNNConfig(in_channels=1, n_classes=2, widths=(8, 16, 16, 16, 16), hidden=16, dropout=0.1)


def impulses_or_noise(n, length, seed):
    """Class 0: white noise; class 1: the same plus decaying 3 kHz bursts every ~100 samples."""
    rng = np.random.default_rng(seed)
    y = np.arange(n) % 2
    X = rng.standard_normal((n, 1, length)).astype(np.float32)
    burst = (np.exp(-np.arange(40) / 8) * np.sin(2 * np.pi * 0.12 * np.arange(40))).astype(np.float32)
    for i in np.flatnonzero(y):
        for start in range(int(rng.integers(100)), length - 40, 100):
            X[i, 0, start:start + 40] += 5 * burst
    return X, y


def config(**changes):
    base = dict(epochs=8, lr=5e-3, patience=3, seed=0, device="cpu", num_threads=1,
                progress=False, model=SMALL)
    return TrainConfig(**{**base, **changes})


@pytest.fixture(scope="module")
def data():
    return impulses_or_noise(160, 512, seed=0), impulses_or_noise(60, 512, seed=1)


def test_forward_shapes():
    model = WDCNN(CNNConfig(in_channels=3, n_classes=4)).eval()
    for length in (2048, 1024, 300, 16):
        assert model(torch.zeros(5, 3, length)).shape == (5, 4)
    assert WDCNN().config.widths == (16, 32, 64, 64, 64)
    first = WDCNN().features[0]
    assert (first.kernel_size, first.stride, first.padding) == ((64,), (16,), (24,))
    assert sum(isinstance(m, torch.nn.Conv1d) for m in WDCNN().modules()) == 5


@pytest.mark.slow
def test_short_training_learns_and_is_deterministic(data):
    (X, y), (Xv, yv) = data

    def run():
        return train_cnn(loader(X, y, 16, shuffle=True), loader(Xv, yv, 64), config())

    model, history = run()
    assert history["epochs"][history["best_epoch"]]["val_accuracy"] >= 0.95
    assert np.mean(predict_proba(model, Xv).argmax(axis=1) == yv) >= 0.95
    assert history["epochs"][0]["lr"] == pytest.approx(5e-3)
    assert history["epochs"][-1]["lr"] < 5e-3
    json.dumps(history)
    again, history2 = run()
    for key, value in model.state_dict().items():
        assert torch.equal(value, again.state_dict()[key]), key
    assert history == history2
    other, _ = train_cnn(loader(X, y, 16, shuffle=True), loader(Xv, yv, 64),
                         config(seed=1, epochs=1))
    assert not torch.equal(other.features[0].weight, model.features[0].weight)


@pytest.mark.slow
def test_early_stopping_keeps_the_best_epoch(data):
    (X, y), _ = data
    noise = np.random.default_rng(3).standard_normal((40, 1, 512)).astype(np.float32)
    labels = np.arange(40) % 2  # random labels: validation cannot improve for long
    model, history = train_cnn(loader(X, y, 16, shuffle=True),
                               loader(noise, labels, 64),
                               config(epochs=30, patience=2, monitor="val_accuracy"))
    assert history["stopped_early"]
    assert len(history["epochs"]) == history["best_epoch"] + 3
    best = max(row["val_accuracy"] for row in history["epochs"])
    assert history["best_value"] == best
    assert np.mean(predict_proba(model, noise).argmax(axis=1) == labels) == pytest.approx(best)


def test_checkpoint_round_trip(tmp_path, data):
    (X, _), _ = data
    torch.manual_seed(0)
    model = WDCNN(CNNConfig(in_channels=1, n_classes=4, widths=(8, 8, 8), hidden=8)).eval()
    with torch.no_grad():
        model.features[1].running_mean.uniform_(-0.1, 0.1)  # buffers travel too
    expected = predict_proba(model, X[:20])
    save_checkpoint(tmp_path / "ckpt", model, {"length": 512, "fs": 25600.0,
                                               "channels": ["acc_bR1_y"], "normalization": "window"})
    loaded, info = load_checkpoint(tmp_path / "ckpt")
    np.testing.assert_array_equal(predict_proba(loaded, X[:20]), expected)
    assert info["classes"] == ["normal", "inner", "outer", "rolling_element"]
    assert info["architecture"]["widths"] == [8, 8, 8] and info["channels"] == ["acc_bR1_y"]
    assert set(torch.load(tmp_path / "ckpt" / "model.pt", weights_only=True)) == \
        set(model.state_dict())


def test_bad_checkpoints(tmp_path):
    model = WDCNN(SMALL)
    with pytest.raises(CheckpointError, match="no such checkpoint file"):
        load_checkpoint(tmp_path / "none")
    with pytest.raises(CheckpointError, match="2 outputs"):
        save_checkpoint(tmp_path / "c", model, {})
    with pytest.raises(CheckpointError, match="not JSON-ready"):
        save_checkpoint(tmp_path / "c", model, {"classes": ["normal", "inner"], "fs": object()})
    save_checkpoint(tmp_path / "c", model, {"classes": ["normal", "inner"]})
    (tmp_path / "c" / "model.pt").write_bytes(b"garbage")
    with pytest.raises(CheckpointError, match=r"model.pt: not a readable weights file \(\w+\)$"):
        load_checkpoint(tmp_path / "c")
    save_checkpoint(tmp_path / "c", model, {"classes": ["normal", "inner"]})
    info = json.loads((tmp_path / "c" / "model.json").read_text())
    info["architecture"]["hidden"] = 17
    (tmp_path / "c" / "model.json").write_text(json.dumps(info))
    with pytest.raises(CheckpointError, match="cannot load the weights"):
        load_checkpoint(tmp_path / "c")
    (tmp_path / "c" / "model.json").write_text("{not json")
    with pytest.raises(CheckpointError, match="not valid JSON"):
        load_checkpoint(tmp_path / "c")


def test_config_validation():
    cfg = TrainConfig.from_dict({"epochs": 3, "model": {"in_channels": 2},
                                 "augment": {"snr_db": [5, 20]}})
    assert cfg.model.in_channels == 2 and cfg.augment.snr_db == (5.0, 20.0)
    with pytest.raises(ValueError, match="unknown key 'model.width'"):
        TrainConfig.from_dict({"model": {"width": 3}})
    with pytest.raises(ValueError, match="monitor"):
        TrainConfig(monitor="f1")
    with pytest.raises(ValueError, match="epochs"):
        TrainConfig(epochs=0)
    with pytest.raises(ValueError, match="augment.snr_db"):
        Augment(snr_db=(20.0, 5.0))
    with pytest.raises(ValueError, match="augment.snr_db"):
        Augment(snr_db=10.0)


def test_augmentation():
    x = torch.randn(200, 2, 256)
    g = torch.Generator().manual_seed(0)
    assert torch.equal(Augment(gain_db=0.0, noise_probability=0.0)(x, g), x)
    gained = Augment(gain_db=6.0, noise_probability=0.0)(x, g)
    ratio = gained / x
    assert torch.allclose(ratio, ratio[:, :1, :1].expand_as(ratio), rtol=1e-4)
    assert ratio.min() >= 10 ** (-6 / 20) - 1e-6 and ratio.max() <= 10 ** (6 / 20) + 1e-6
    noisy = Augment(gain_db=0.0, snr_db=(10.0, 10.0), noise_probability=1.0)(x, g)
    snr = 10 * torch.log10(x.pow(2).mean() / (noisy - x).pow(2).mean())
    assert float(snr) == pytest.approx(10.0, abs=0.3)
    a = Augment()(x, torch.Generator().manual_seed(5))
    assert torch.equal(a, Augment()(x, torch.Generator().manual_seed(5)))


@pytest.mark.slow
def test_training_from_streamed_shards(tmp_path):
    rows = []
    for i in range(8):
        X, _ = impulses_or_noise(2, 2048, seed=10 + i)  # (noise, impulses) of one seed
        for label, name in ((0, "normal"), (1, "inner")):
            rows.append(synthetic_row(f"r{i}{name}/clean", "train" if i < 6 else "val", name,
                                      {"acc_bR1_y": X[label, 0]}))
    root = write_shards(tmp_path, rows, rows_per_group=4)

    def windows(split):
        return load_windows(root, split, WindowSpec(length=512))[0]

    train = DataLoader(WindowDataset(windows("train"), shuffle=True, buffer_size=16),
                       batch_size=16)
    val = DataLoader(WindowDataset(windows("val")), batch_size=32)
    model, history = train_cnn(train, val, config(epochs=3, patience=3,
                                                  augment=Augment(snr_db=(10.0, 30.0))))
    assert [row["epoch"] for row in history["epochs"]] == [0, 1, 2]
    assert history["epochs"][-1]["train_loss"] < history["epochs"][0]["train_loss"]
    scores, labels, index = predict_iterable(model, val)
    assert scores.shape == (16, 2) and labels.tolist() == [0] * 4 + [1] * 4 + [0] * 4 + [1] * 4
    assert index.tolist() == [0] * 4 + [1] * 4 + [2] * 4 + [3] * 4
    np.testing.assert_allclose(scores.sum(axis=1), 1.0)


def test_the_envelope_front_end_puts_a_modulation_on_its_order_bin_in_one_band():
    from diagnostics.models.wdcnn import ENVELOPE_BANDS, EnvelopeSpectrum
    spr, length, order = 256, 8192, 5.25          # 32 revolutions: bin 5.25 * 32 = 168
    t = np.arange(length) / spr                    # in revolutions
    carrier = np.sin(2 * np.pi * 0.3 * spr * t)   # 0.6 of Nyquist: the last band
    x = (1 + np.cos(2 * np.pi * order * t)) * carrier
    x = x + 0.1 * np.random.default_rng(0).standard_normal(length)
    lines = EnvelopeSpectrum(spr, 24.0)(torch.tensor(x, dtype=torch.float32)[None, None])
    assert lines.shape == (1, len(ENVELOPE_BANDS), 24 * length // spr)
    last = lines[0, -1].numpy()
    assert int(np.argmax(last)) + 1 == round(order * length / spr)   # bin 1 is lines[0]
    line = round(order * length / spr) - 1
    assert last[line] > 100 * np.median(last)
    assert last[line] > 3 * lines[0, :-1, line].max()       # the band that holds the carrier
    louder = EnvelopeSpectrum(spr, 24.0)(torch.tensor(10 * x, dtype=torch.float32)[None, None])
    assert torch.allclose(lines, louder, atol=1e-4)               # free of the level


def test_a_cnn_with_the_envelope_front_end_needs_its_order_tracking():
    with pytest.raises(ValueError, match="samples_per_rev"):
        WDCNN(CNNConfig(front_end="envelope_spectrum"))
    model = WDCNN(CNNConfig(front_end="envelope_spectrum", samples_per_rev=256))
    assert model(torch.zeros(3, 1, 4096)).shape == (3, 4)


def test_batch_norm_reestimation_takes_the_target_windows_statistics_and_keeps_the_weights():
    from diagnostics.models.wdcnn import reestimate_batch_norm
    torch.manual_seed(0)
    model = WDCNN(CNNConfig())
    weights = {k: v.clone() for k, v in model.state_dict().items() if "running" not in k
               and "num_batches" not in k}
    target = 5.0 + 3.0 * torch.randn(40, 1, 2048)         # another machine's level
    batches = [(target[i:i + 8],) for i in range(0, 40, 8)]   # equal sizes: mean of means
    reestimate_batch_norm(model, batches)
    first_conv, first_bn = model.features[0], model.features[1]
    with torch.no_grad():
        z = first_conv(target)
    torch.testing.assert_close(first_bn.running_mean, z.mean(dim=(0, 2)), rtol=1e-4, atol=1e-4)
    assert first_bn.momentum == 0.1 and not model.training
    for key, value in model.state_dict().items():
        if key in weights:
            assert torch.equal(value, weights[key]), key
