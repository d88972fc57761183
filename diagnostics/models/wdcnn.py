"""A WDCNN-style 1-D CNN for bearing-fault classification: model, training, checkpoints.

WDCNN (wide first-layer kernel deep CNN): a wide, strided first convolution that
acts as a learned filter bank and down-sampler, then small-kernel blocks, global
average pooling (so any window length >= 16 works) and a small classifier head.
Batches are (x (B, c, length) float32, window rates (B,) Hz, y (B,) int64[, record
indices (B,)]): what a DataLoader over :class:`diagnostics.models.torch_data.WindowDataset`
or :func:`diagnostics.models.torch_data.array_loader` yields.
Checkpoints are a state dict (model.pt) plus JSON (model.json).
"""
from __future__ import annotations

from contextlib import contextmanager
import copy
from dataclasses import asdict, dataclass, field, fields, is_dataclass
import json
import math
import os
from pathlib import Path
from typing import Any, Iterable

import numpy as np
import torch
from torch import nn

from datagen.dataset import CLASSES, first_line
from datagen.reading import read_json, regular_size
from datagen.progress import progress_bar

from .weights import load_into

CHECKPOINT_FORMAT = "rotorbench.wdcnn"
CHECKPOINT_CONFIG, CHECKPOINT_WEIGHTS = "model.json", "model.pt"
CHECKPOINT_FILES = (CHECKPOINT_CONFIG, CHECKPOINT_WEIGHTS)
CHECKPOINT_VERSION = 1
MONITORS = ("val_loss", "val_accuracy")
FRONT_ENDS = ("raw", "envelope_spectrum")
# The demodulation bands of the envelope front end, as fractions of the window's
# Nyquist rate: an octave stack, so that a resonance lies in one of them at any speed.
ENVELOPE_BANDS = ((1 / 16, 1 / 8), (1 / 8, 1 / 4), (1 / 4, 1 / 2), (1 / 2, 1.0))
MAX_THREADS = 1024
MAX_EPOCHS = 100_000
# The most weights a network may have (200 MB of float32): a config above it is refused
# before the network is built, and a weights file much larger than it before it is read.
MAX_PARAMETERS = 50_000_000
WEIGHTS_OVERHEAD_BYTES = 1 << 20       # a state dict's names and headers, beside its weights


class CheckpointError(ValueError):
    """A missing, corrupt or mismatched checkpoint, in one line."""


@dataclass(frozen=True)
class CNNConfig:
    """Architecture. widths: filters of the wide first convolution (kernel 64,
    stride 16, padding 24) and of each following block (kernel 3); hidden: units of
    the head's hidden layer; dropout: before the output layer; front_end: ``raw``
    (the network reads the windows) or ``envelope_spectrum`` (it reads their squared
    envelope spectra in ENVELOPE_BANDS, on an order axis up to max_order orders: the
    windows must be order-tracked at samples_per_rev, see :class:`EnvelopeSpectrum`)."""

    in_channels: int = 1
    n_classes: int = len(CLASSES)
    widths: tuple[int, ...] = (16, 32, 64, 64, 64)
    hidden: int = 100
    dropout: float = 0.3
    front_end: str = "raw"
    samples_per_rev: float | None = None
    max_order: float = 24.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "widths", tuple(self.widths))
        if self.front_end not in FRONT_ENDS:
            raise ValueError(f"model.front_end = {self.front_end!r}: expected one of "
                             + ", ".join(FRONT_ENDS))
        if self.samples_per_rev is not None and not (
                isinstance(self.samples_per_rev, (int, float)) and self.samples_per_rev >= 4):
            raise ValueError(f"model.samples_per_rev = {self.samples_per_rev!r}: expected a "
                             "number >= 4 (the order tracking of the windows)")
        if not (isinstance(self.max_order, (int, float)) and 0 < self.max_order < 1e4):
            raise ValueError(f"model.max_order = {self.max_order!r}: expected a number of "
                             "shaft orders in (0, 10000)")
        for name in ("in_channels", "n_classes", "hidden"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"model.{name} = {value!r}: expected an integer >= 1")
        if not self.widths or any(isinstance(w, bool) or not isinstance(w, int) or w < 1
                                  for w in self.widths):
            raise ValueError(f"model.widths = {list(self.widths)!r}: expected integers >= 1")
        if not 0 <= self.dropout < 1:
            raise ValueError(f"model.dropout = {self.dropout!r}: expected a number in [0, 1)")
        count = self.parameter_count()
        if count > MAX_PARAMETERS:
            raise ValueError(f"model.widths = {list(self.widths)!r}, hidden = {self.hidden}: "
                             f"about {count:.3g} weights ({4 * count / 1e9:.3g} GB), more than "
                             f"the {MAX_PARAMETERS:.3g} a network here may have")

    def parameter_count(self) -> int:
        """The network's weights and batch-norm statistics, counted from the config
        (WDCNN's layers), without building it."""
        inputs = self.in_channels * (len(ENVELOPE_BANDS) if self.front_end == "envelope_spectrum"
                                     else 1)
        convolutions = [(inputs, self.widths[0], 64), *((a, b, 3) for a, b in
                                                        zip(self.widths, self.widths[1:]))]
        total = sum(c_in * c_out * kernel + c_out + 4 * c_out + 1      # + batch norm
                    for c_in, c_out, kernel in convolutions)
        return total + (self.widths[-1] + 1) * self.hidden + (self.hidden + 1) * self.n_classes


@dataclass(frozen=True)
class Augment:
    """Random gain and additive white noise, per window, applied to training batches.

    gain_db: gain drawn uniformly in [-gain_db, +gain_db] dB; snr_db: (low, high)
    range of the SNR of the added noise (dB, against the window's mean square);
    noise_probability: the share of windows that get noise.
    """

    gain_db: float = 6.0
    snr_db: tuple[float, float] = (0.0, 30.0)
    noise_probability: float = 0.5

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, "snr_db", tuple(float(v) for v in self.snr_db))
        except (TypeError, ValueError):
            raise ValueError(f"augment.snr_db = {self.snr_db!r}: expected [low, high] dB") from None
        if not (math.isfinite(self.gain_db) and self.gain_db >= 0):
            raise ValueError(f"augment.gain_db = {self.gain_db!r}: expected a number >= 0")
        if len(self.snr_db) != 2 or not all(math.isfinite(v) for v in self.snr_db) \
                or self.snr_db[0] > self.snr_db[1]:
            raise ValueError(f"augment.snr_db = {list(self.snr_db)!r}: expected [low, high] dB")
        if not 0 <= self.noise_probability <= 1:
            raise ValueError(f"augment.noise_probability = {self.noise_probability!r}: "
                             "expected a number in [0, 1]")

    def __call__(self, x: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        """Augmented copy of a batch x (B, c, length)."""
        shape = (x.shape[0], 1, 1)

        def uniform(low: float, high: float) -> torch.Tensor:
            u = torch.rand(shape, generator=generator, device=x.device, dtype=x.dtype)
            return low + (high - low) * u

        x = x * 10 ** (uniform(-self.gain_db, self.gain_db) / 20)
        power = x.pow(2).mean(dim=-1, keepdim=True)
        sigma = torch.sqrt(power / 10 ** (uniform(*self.snr_db) / 10))
        noisy = uniform(0.0, 1.0) < self.noise_probability
        noise = torch.randn(x.shape, generator=generator, device=x.device, dtype=x.dtype)
        return x + noise * sigma * noisy


@dataclass(frozen=True)
class TrainConfig:
    """Training. epochs: at most (8, the validation split's choice: the cosine
    schedule then anneals the rate within them); lr: AdamW's peak learning rate,
    annealed by a cosine schedule over the epochs; patience: epochs without improvement of
    ``monitor`` (val_loss or val_accuracy) before stopping (the best epoch's
    weights are kept); device: ``auto`` (CUDA when present), ``cpu``, ``cuda``...;
    num_threads: CPU threads (None: every core); augment: None or an Augment;
    class_weights: weight of each class in the loss (None: equal), e.g. inverse
    class frequencies so that a rare class is not sacrificed to a common one."""

    epochs: int = 8
    lr: float = 3e-3
    weight_decay: float = 1e-4
    patience: int = 5
    monitor: str = "val_loss"
    seed: int = 0
    device: str = "auto"
    num_threads: int | None = None
    progress: bool = True
    augment: Augment | None = None
    class_weights: tuple[float, ...] | None = None
    model: CNNConfig = field(default_factory=CNNConfig)

    def __post_init__(self) -> None:
        for name in ("epochs", "patience"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) \
                    or not 1 <= value <= MAX_EPOCHS:
                raise ValueError(f"{name} = {value!r}: expected an integer from 1 to "
                                 f"{MAX_EPOCHS}")
        if not (math.isfinite(self.lr) and self.lr > 0) or not self.weight_decay >= 0:
            raise ValueError(f"lr = {self.lr!r}, weight_decay = {self.weight_decay!r}: expected "
                             "lr > 0 and weight_decay >= 0")
        if self.monitor not in MONITORS:
            raise ValueError(f"monitor = {self.monitor!r}: expected one of " + ", ".join(MONITORS))
        if self.num_threads is not None and (isinstance(self.num_threads, bool)
                                             or not isinstance(self.num_threads, int)
                                             or not 1 <= self.num_threads <= MAX_THREADS):
            raise ValueError(f"num_threads = {self.num_threads!r}: expected an integer from 1 "
                             f"to {MAX_THREADS}")
        if self.class_weights is not None:
            weights = tuple(float(w) for w in self.class_weights)
            if len(weights) != self.model.n_classes or not all(math.isfinite(w) and w > 0
                                                                for w in weights):
                raise ValueError(f"class_weights = {list(self.class_weights)!r}: expected "
                                 f"{self.model.n_classes} positive numbers")
            object.__setattr__(self, "class_weights", weights)

    @classmethod
    def from_dict(cls, tree: dict[str, Any]) -> "TrainConfig":
        """From a plain dict (e.g. a TOML table) with optional ``model`` and ``augment``
        sub-tables; an unknown key raises ValueError naming it."""
        if not isinstance(tree, dict):
            raise ValueError(f"train = {tree!r}: expected a table")
        tree = dict(tree)
        model = _from_dict(CNNConfig, tree.pop("model", {}), "model")
        augment = tree.pop("augment", None)
        if augment is not None:
            augment = _from_dict(Augment, augment, "augment")
        return _from_dict(cls, {**tree, "model": model, "augment": augment}, "")


def _from_dict(kind, tree: dict[str, Any], prefix: str):
    if not isinstance(tree, dict):
        raise ValueError(f"{prefix or 'config'}: expected a table, got {tree!r}")
    known = {f.name for f in fields(kind)}
    for key in tree:
        if key not in known:
            where = f"{prefix}.{key}" if prefix else key
            raise ValueError(f"unknown key {where!r}; expected one of " + ", ".join(sorted(known)))
    try:
        return kind(**tree)
    except TypeError as exc:    # a value of the wrong type, e.g. lr = "x"
        given = ", ".join(f"{key} = {value!r}" for key, value in tree.items()
                          if value is not None and not is_dataclass(value))
        raise ValueError(f"{prefix or 'train'}: {first_line(exc)} (given {given})") from None


class EnvelopeSpectrum(nn.Module):
    """(B, c, length) order-tracked windows -> (B, c x len(ENVELOPE_BANDS), bins): in
    each band, the spectrum of the squared envelope (the analytic signal of the band,
    by FFT), its bins 1 .. max_order orders (bin k is k x samples_per_rev / length
    orders), as log(1 + S / mean S) of each window and band: a level-free line
    spectrum whose fault lines sit on the same bins at every speed."""

    def __init__(self, samples_per_rev: float, max_order: float):
        super().__init__()
        self.samples_per_rev, self.max_order = float(samples_per_rev), float(max_order)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        batch, channels, length = x.shape
        spectrum = torch.fft.rfft(x, dim=-1)
        k = torch.arange(spectrum.shape[-1], device=x.device) / (length / 2)
        masks = torch.stack([(k >= low) & (k < high) for low, high in ENVELOPE_BANDS])
        analytic = torch.fft.ifft(spectrum.unsqueeze(2) * masks, n=length, dim=-1)
        envelope = analytic.real.square() + analytic.imag.square()
        envelope = envelope - envelope.mean(dim=-1, keepdim=True)
        bins = max(16, min(length // 2, math.ceil(self.max_order * length
                                                  / self.samples_per_rev)))
        lines = torch.fft.rfft(envelope, dim=-1)[..., 1:bins + 1].abs().square()
        lines = torch.log1p(lines / lines.mean(dim=-1, keepdim=True).clamp_min(1e-30))
        return lines.reshape(batch, channels * len(ENVELOPE_BANDS), -1)


class WDCNN(nn.Module):
    """(B, in_channels, length) float32 -> (B, n_classes) logits."""

    def __init__(self, config: CNNConfig | None = None):
        super().__init__()
        self.config = config or CNNConfig()
        widths = self.config.widths
        inputs = self.config.in_channels
        self.front = None
        if self.config.front_end == "envelope_spectrum":
            if self.config.samples_per_rev is None:
                raise ValueError("model.front_end = 'envelope_spectrum' reads order-tracked "
                                 "windows: give model.samples_per_rev")
            self.front = EnvelopeSpectrum(self.config.samples_per_rev, self.config.max_order)
            inputs *= len(ENVELOPE_BANDS)
        layers = [nn.Conv1d(inputs, widths[0], 64, stride=16, padding=24),
                  nn.BatchNorm1d(widths[0]), nn.ReLU(), nn.MaxPool1d(2, ceil_mode=True)]
        for c_in, c_out in zip(widths[:-1], widths[1:]):
            layers += [nn.Conv1d(c_in, c_out, 3, padding=1), nn.BatchNorm1d(c_out), nn.ReLU(),
                       nn.MaxPool1d(2, ceil_mode=True)]
        self.features = nn.Sequential(*layers)
        self.head = nn.Sequential(nn.Linear(widths[-1], self.config.hidden), nn.ReLU(),
                                  nn.Dropout(self.config.dropout),
                                  nn.Linear(self.config.hidden, self.config.n_classes))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.front is not None:
            x = self.front(x)
        return self.head(self.features(x).mean(dim=-1))


def select_device(name: str = "auto") -> torch.device:
    """``auto``: the first CUDA device when there is one, else the CPU."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    try:
        device = torch.device(name)
    except RuntimeError:
        raise ValueError(f"device = {name!r}: expected auto, cpu or cuda[:N]") from None
    if device.type == "cuda" and not torch.cuda.is_available():
        raise ValueError(f"device = {name!r}: CUDA is not available")
    return device


@contextmanager
def _deterministic(seed: int):
    """Seeded RNGs and deterministic kernels inside; the global switches restored after."""
    previous = (torch.are_deterministic_algorithms_enabled(),
                torch.is_deterministic_algorithms_warn_only_enabled(),
                torch.backends.cudnn.benchmark, torch.backends.cudnn.deterministic)
    os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", ":4096:8")
    torch.manual_seed(seed)
    np.random.seed(seed % 2 ** 32)
    torch.use_deterministic_algorithms(True, warn_only=True)
    torch.backends.cudnn.benchmark, torch.backends.cudnn.deterministic = False, True
    try:
        yield
    finally:
        torch.use_deterministic_algorithms(previous[0], warn_only=previous[1])
        torch.backends.cudnn.benchmark, torch.backends.cudnn.deterministic = previous[2:]


def _set_epoch(iterable: Iterable, epoch: int) -> None:
    """Tell a WindowDataset (bare or under a DataLoader) which epoch it serves."""
    for obj in (iterable, getattr(iterable, "dataset", None)):
        if hasattr(obj, "set_epoch"):
            obj.set_epoch(epoch)
            return


def _run_epoch(model: nn.Module, batches: Iterable, device: torch.device,
               optimizer: torch.optim.Optimizer | None = None, augment: Augment | None = None,
               generator: torch.Generator | None = None,
               class_weights: tuple[float, ...] | None = None) -> tuple[float, float]:
    """Mean loss and accuracy over one pass; trains when an optimizer is given."""
    weight = None if class_weights is None else torch.tensor(class_weights, device=device)
    loss_fn = nn.CrossEntropyLoss(weight=weight, reduction="sum")
    model.train(optimizer is not None)
    total_loss, correct, count = 0.0, 0, 0
    with torch.set_grad_enabled(optimizer is not None):
        for batch in batches:
            x = batch[0].to(device, non_blocking=True).float()
            y = batch[2].to(device, non_blocking=True).long()
            if augment is not None and optimizer is not None:
                x = augment(x, generator)
            logits = model(x)
            loss = loss_fn(logits, y)
            if optimizer is not None:
                optimizer.zero_grad(set_to_none=True)
                (loss / len(y)).backward()
                optimizer.step()
            total_loss += float(loss.detach())
            correct += int((logits.argmax(dim=1) == y).sum())
            count += len(y)
    if count == 0:
        raise ValueError("the " + ("training" if optimizer is not None else "validation")
                         + " data yielded no batches")
    return total_loss / count, correct / count


def train_cnn(train_iterable: Iterable, val_iterable: Iterable,
              config: TrainConfig | dict | None = None) -> tuple[WDCNN, dict[str, Any]]:
    """Train a WDCNN with AdamW and a cosine learning-rate schedule, early stopping on
    the validation monitor. Both iterables are re-iterated every epoch (DataLoaders).

    Returns the model with the best epoch's weights (in eval mode, on the training
    device) and a JSON-ready history: ``epochs`` (per epoch: epoch, lr, train_loss,
    train_accuracy, val_loss, val_accuracy), ``best_epoch``, ``best_value``,
    ``monitor``, ``stopped_early``, ``device``. The same seed, data order and
    thread count give the same weights. Runs on ``num_threads`` CPU threads (default
    every core) and restores torch's thread count after.
    """
    cfg = TrainConfig.from_dict(config) if isinstance(config, dict) else config or TrainConfig()
    device = select_device(cfg.device)
    threads = torch.get_num_threads()
    torch.set_num_threads(cfg.num_threads or os.cpu_count() or 1)
    try:
        with _deterministic(cfg.seed):
            model, history = _train(train_iterable, val_iterable, cfg, device)
    finally:
        torch.set_num_threads(threads)
    return model, history


def _train(train_iterable: Iterable, val_iterable: Iterable, cfg: TrainConfig,
           device: torch.device) -> tuple[WDCNN, dict[str, Any]]:
    """The training loop of train_cnn, inside its deterministic context."""
    model = WDCNN(cfg.model).to(device)
    optimizer = torch.optim.AdamW(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    schedule = torch.optim.lr_scheduler.CosineAnnealingLR(optimizer, T_max=cfg.epochs)
    generator = torch.Generator(device=device).manual_seed(cfg.seed)
    sign = 1.0 if cfg.monitor == "val_loss" else -1.0
    best, best_epoch, best_state, waited, rows = math.inf, -1, None, 0, []
    bar = progress_bar(range(cfg.epochs), show=cfg.progress, desc="cnn training", unit="epoch")
    for epoch in bar:
        _set_epoch(train_iterable, epoch)
        lr = optimizer.param_groups[0]["lr"]
        train_loss, train_acc = _run_epoch(model, train_iterable, device, optimizer,
                                           cfg.augment, generator, cfg.class_weights)
        val_loss, val_acc = _run_epoch(model, val_iterable, device,
                                       class_weights=cfg.class_weights)
        if not (math.isfinite(train_loss) and math.isfinite(val_loss)):
            raise ValueError(f"training diverged at epoch {epoch} (loss {train_loss:g}, "
                             f"validation loss {val_loss:g}); try a smaller lr")
        schedule.step()
        rows.append({"epoch": epoch, "lr": lr, "train_loss": train_loss,
                     "train_accuracy": train_acc, "val_loss": val_loss,
                     "val_accuracy": val_acc})
        bar.set_postfix(train_loss=f"{train_loss:.3f}", val_loss=f"{val_loss:.3f}",
                        val_acc=f"{val_acc:.3f}")
        value = sign * rows[-1][cfg.monitor]
        if value < best:
            best, best_epoch, waited = value, epoch, 0
            best_state = copy.deepcopy(model.state_dict())
        else:
            waited += 1
            if waited >= cfg.patience:
                break
    bar.close()
    model.load_state_dict(best_state)
    model.eval()
    history = {"epochs": rows, "best_epoch": best_epoch, "best_value": sign * best,
               "monitor": cfg.monitor, "stopped_early": len(rows) < cfg.epochs,
               "device": str(device)}
    return model, history


def _model_device(model: nn.Module) -> torch.device:
    return next(model.parameters()).device


def reestimate_batch_norm(model: nn.Module, batches: Iterable) -> nn.Module:
    """Replace the running mean and variance of every batch-norm layer by those of the
    windows of ``batches`` (x first in each batch; labels unread), averaged over all
    of them: unsupervised adaptation to a target machine (AdaBN). Weights stay."""
    layers = [m for m in model.modules() if isinstance(m, nn.modules.batchnorm._BatchNorm)]
    momenta = [m.momentum for m in layers]
    for layer in layers:
        layer.reset_running_stats()
        layer.momentum = None                      # a cumulative average
    device = next(model.parameters()).device
    model.train()
    try:
        with torch.no_grad():
            for batch in batches:
                model(batch[0].to(device).float())
    finally:
        for layer, momentum in zip(layers, momenta):
            layer.momentum = momentum
        model.eval()
    return model


@torch.no_grad()
def predict_proba(model: nn.Module, X, batch_size: int = 256) -> np.ndarray:
    """Class probabilities (n, n_classes) float64 of windows X (n, c, length), in batches,
    on the model's device."""
    model.eval()
    device = _model_device(model)
    X = torch.as_tensor(np.asarray(X, dtype=np.float32)) if not torch.is_tensor(X) else X.float()
    if X.ndim != 3:
        raise ValueError(f"windows of shape {tuple(X.shape)}: expected (n, channels, length)")
    parts = [torch.softmax(model(X[i:i + batch_size].to(device)), dim=1).cpu()
             for i in range(0, len(X), batch_size)]
    if not parts:
        return np.zeros((0, model.config.n_classes))
    return torch.cat(parts).double().numpy()


@torch.no_grad()
def predict_iterable(model: nn.Module, batches: Iterable) -> tuple[np.ndarray, np.ndarray,
                                                                    np.ndarray | None]:
    """Probabilities (n, n_classes), labels (n,) and, when the batches carry them as a
    fourth item (WindowDataset), record indices (n,) over a pass of ``batches``."""
    model.eval()
    device = _model_device(model)
    scores, labels, indices = [], [], []
    for batch in batches:
        scores.append(torch.softmax(model(batch[0].to(device).float()), dim=1).cpu())
        labels.append(batch[2])
        if len(batch) > 3:
            indices.append(batch[3])
    if not scores:
        raise ValueError("the data yielded no batches")
    index = torch.cat(indices).numpy() if indices else None
    return torch.cat(scores).double().numpy(), torch.cat(labels).numpy(), index


def save_checkpoint(directory: str | Path, model: WDCNN, config: dict[str, Any]) -> Path:
    """Write ``model.pt`` (state dict) and ``model.json`` (``config``: class names,
    window length, fs, channels, normalization..., plus format, version and the
    model's ``architecture``) into directory; returns it. ``classes`` defaults to
    CLASSES. Files are written under a temporary name, then renamed."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    architecture = {**asdict(model.config), "widths": list(model.config.widths)}
    info = {"classes": list(CLASSES), **config, "format": CHECKPOINT_FORMAT,
            "version": CHECKPOINT_VERSION, "architecture": architecture}
    if len(info["classes"]) != model.config.n_classes:
        raise CheckpointError(f"{len(info['classes'])} class names for a model with "
                              f"{model.config.n_classes} outputs")
    try:
        text = json.dumps(info, indent=2, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise CheckpointError(f"checkpoint config is not JSON-ready: {exc}") from None
    state = {k: v.detach().cpu() for k, v in model.state_dict().items()}
    for name, write in ((CHECKPOINT_WEIGHTS, lambda p: torch.save(state, p)),
                        (CHECKPOINT_CONFIG, lambda p: p.write_text(text + "\n"))):
        partial = directory / f".{name}.partial"
        write(partial)
        partial.replace(directory / name)
    return directory


def load_checkpoint(directory: str | Path, device: str = "cpu") -> tuple[WDCNN, dict[str, Any]]:
    """The model (eval mode, on device) and the model.json dict of a checkpoint."""
    directory = Path(directory)
    paths = tuple(directory / name for name in CHECKPOINT_FILES)
    for path in paths:
        if not path.is_file():
            raise CheckpointError(f"{path}: no such checkpoint file")
    try:
        info = read_json(paths[0])
    except (OSError, ValueError) as exc:
        raise CheckpointError(f"{paths[0]}: not valid JSON ({exc})") from None
    if not isinstance(info, dict) or info.get("format") != CHECKPOINT_FORMAT:
        raise CheckpointError(f"{paths[0]}: not a {CHECKPOINT_FORMAT} checkpoint")
    if info.get("version") != CHECKPOINT_VERSION:
        raise CheckpointError(f"{paths[0]}: version {info.get('version')!r}, this reader "
                              f"reads {CHECKPOINT_VERSION}")
    try:
        config = _from_dict(CNNConfig, info.get("architecture"), "architecture")
    except (TypeError, ValueError) as exc:
        raise CheckpointError(f"{paths[0]}: {first_line(exc)}") from None
    try:
        regular_size(paths[1], 4 * config.parameter_count() + WEIGHTS_OVERHEAD_BYTES)
    except (OSError, ValueError) as exc:
        raise CheckpointError(f"{paths[1]}: {first_line(exc)}, more than the weights of "
                              f"{paths[0].name}'s architecture") from None
    model = load_into(WDCNN(config), paths[1], CheckpointError)
    return model.to(select_device(device)).eval(), info
