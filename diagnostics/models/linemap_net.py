"""A small network on line maps (:mod:`diagnostics.representations.linemaps`): each row
(a bearing seen on a channel) is an image of bands x (series x harmonics) x offsets;
convolutions along the offsets (shared by every line and band: a line's shape around
where it should be), the strongest response over the offsets, then a head over every
line.

Training is early-stopped on the validation rows' loss; the checkpoint is a state dict
(``linemap.pt``, loaded with ``weights_only=True``) and its JSON (``linemap.json``).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass
import json
import math
from pathlib import Path

import numpy as np
import torch
from torch import nn

from datagen.dataset import CLASSES, first_line, write_atomic
from datagen.progress import progress_bar
from datagen.reading import read_json, regular_size

from ..representations.linemaps import SHAPE
from .weights import load_into

WEIGHTS_FILE = "linemap.pt"
CONFIG_FILE = "linemap.json"
FORMAT = "rotorbench.linemap-net"
MAX_WEIGHTS = 10_000_000        # a configuration larger than this is refused
WEIGHTS_OVERHEAD_BYTES = 1 << 20  # a state dict's file beyond 4 bytes a weight


class LineMapError(ValueError):
    """A network configuration or checkpoint that cannot be used, in one line."""


@dataclass(frozen=True)
class LineMapNetConfig:
    """widths: filters of the two convolutions along the offsets (kernel 3); hidden:
    units of the head; dropout before the output; epochs, lr, batch_size, patience:
    the training (Adam, early-stopped on the validation loss)."""

    widths: tuple[int, int] = (16, 16)
    hidden: int = 64
    dropout: float = 0.2
    epochs: int = 30
    lr: float = 2e-3
    batch_size: int = 256
    patience: int = 5

    @classmethod
    def from_dict(cls, values: dict) -> "LineMapNetConfig":
        unknown = sorted(set(values) - set(cls.__dataclass_fields__))
        if unknown:
            raise LineMapError(f"linemap net: unknown key {unknown[0]!r}: expected one of "
                               + ", ".join(cls.__dataclass_fields__))
        config = cls(**{**values, **({"widths": tuple(values["widths"])}
                                     if "widths" in values else {})})
        for name in ("hidden", "epochs", "batch_size", "patience"):
            value = getattr(config, name)
            if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= 100_000:
                raise LineMapError(f"linemap net: {name} = {value!r}: expected an integer in "
                                   "[1, 100000]")
        if len(config.widths) != 2 or not all(isinstance(w, int) and 1 <= w <= 4096
                                              for w in config.widths):
            raise LineMapError(f"linemap net: widths = {list(config.widths)!r}: expected two "
                               "integers in [1, 4096]")
        if not (0 <= config.dropout < 1 and 0 < config.lr < 1):
            raise LineMapError("linemap net: dropout in [0, 1) and lr in (0, 1) expected")
        if config.parameter_count() > MAX_WEIGHTS:
            raise LineMapError(f"linemap net: {config.parameter_count()} weights, more than "
                               f"{MAX_WEIGHTS}")
        return config

    def parameter_count(self) -> int:
        """The network's weights and biases, counted without building it."""
        bands, lines, _ = SHAPE
        a, b = self.widths
        return ((bands * 3 + 1) * a + (a * 3 + 1) * b + (b * lines + 1) * self.hidden
                + (self.hidden + 1) * len(CLASSES))


class LineMapNet(nn.Module):
    """(B, *SHAPE) line maps in dB -> (B, len(CLASSES)) logits."""

    def __init__(self, config: LineMapNetConfig):
        super().__init__()
        bands, lines, _ = SHAPE
        a, b = config.widths
        self.conv = nn.Sequential(
            nn.Conv2d(bands, a, kernel_size=(1, 3), padding=(0, 1)), nn.ReLU(),
            nn.Conv2d(a, b, kernel_size=(1, 3), padding=(0, 1)), nn.ReLU())
        self.head = nn.Sequential(nn.Flatten(), nn.Linear(b * lines, config.hidden), nn.ReLU(),
                                  nn.Dropout(config.dropout),
                                  nn.Linear(config.hidden, len(CLASSES)))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        # dB of a few tens: scaled so that the first layer starts near its linear range.
        return self.head(self.conv(x / 10.0).amax(dim=-1))


def _batches(X: np.ndarray, y: np.ndarray, size: int, rng: np.random.Generator | None):
    order = np.arange(len(X)) if rng is None else rng.permutation(len(X))
    for start in range(0, len(X), size):
        pick = order[start:start + size]
        yield torch.from_numpy(X[pick]), torch.from_numpy(y[pick])


def train(X: np.ndarray, y: np.ndarray, X_val: np.ndarray, y_val: np.ndarray,
          config: LineMapNetConfig, seed: int, weights: list[float], progress: bool = False
          ) -> tuple[LineMapNet, dict]:
    """A network trained on rows X (n, *SHAPE) with labels y (n,), early-stopped on the
    validation rows' weighted loss (class weights ``weights``, CLASSES order); a
    progress bar over the epochs where ``progress``. Returns the best epoch's network
    and the history (per epoch: losses, val accuracy)."""
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    model = LineMapNet(config)
    optimizer = torch.optim.Adam(model.parameters(), lr=config.lr)
    loss_fn = nn.CrossEntropyLoss(weight=torch.tensor(weights, dtype=torch.float32))
    X, X_val = X.astype(np.float32), X_val.astype(np.float32)
    y, y_val = y.astype(np.int64), y_val.astype(np.int64)
    best, best_state, epochs, waited = math.inf, None, [], 0
    for epoch in progress_bar(range(config.epochs), show=progress, desc="linemap net",
                              unit="epoch"):
        model.train()
        total = 0.0
        for xb, yb in _batches(X, y, config.batch_size, rng):
            optimizer.zero_grad()
            loss = loss_fn(model(xb), yb)
            loss.backward()
            optimizer.step()
            total += float(loss.detach()) * len(yb)
        val_loss, val_accuracy = _evaluate(model, X_val, y_val, loss_fn, config.batch_size)
        epochs.append({"epoch": epoch, "train_loss": total / max(len(y), 1),
                       "val_loss": val_loss, "val_accuracy": val_accuracy})
        if val_loss < best:
            best, best_state, waited = val_loss, {k: v.clone() for k, v in
                                                  model.state_dict().items()}, 0
        else:
            waited += 1
            if waited >= config.patience:
                break
    if best_state is not None:
        model.load_state_dict(best_state)
    best_epoch = int(np.argmin([e["val_loss"] for e in epochs])) if epochs else 0
    return model.eval(), {"epochs": epochs, "best_epoch": best_epoch}


@torch.no_grad()
def _evaluate(model: LineMapNet, X: np.ndarray, y: np.ndarray, loss_fn, size: int
              ) -> tuple[float, float]:
    model.eval()
    if len(X) == 0:
        return math.inf, math.nan
    losses, right = 0.0, 0
    for xb, yb in _batches(X, y, size, None):
        logits = model(xb)
        losses += float(loss_fn(logits, yb)) * len(yb)
        right += int((logits.argmax(dim=1) == yb).sum())
    return losses / len(y), right / len(y)


@torch.no_grad()
def predict_proba(model: LineMapNet, X: np.ndarray, size: int = 1024) -> np.ndarray:
    """(n, len(CLASSES)) class probabilities of rows X (n, *SHAPE)."""
    model.eval()
    out = [torch.softmax(model(torch.from_numpy(X[s:s + size].astype(np.float32))), dim=1)
           for s in range(0, len(X), size)]
    return torch.cat(out).numpy().astype(np.float64) if out else np.zeros((0, len(CLASSES)))


def save(rundir: Path, model: LineMapNet, config: LineMapNetConfig) -> None:
    """The weights and their JSON, each written atomically."""
    import io
    buffer = io.BytesIO()
    torch.save(model.state_dict(), buffer)
    write_atomic(rundir / WEIGHTS_FILE, buffer.getvalue())
    info = {"format": FORMAT, "classes": list(CLASSES), "shape": list(SHAPE),
            "config": {**asdict(config), "widths": list(config.widths)}}
    write_atomic(rundir / CONFIG_FILE, (json.dumps(info, indent=2) + "\n").encode())


def load(rundir: Path) -> tuple[LineMapNet, LineMapNetConfig]:
    """The network of a run folder; LineMapError naming the file for anything that
    does not fit (another format, other classes or map shape, other weights)."""
    path = rundir / CONFIG_FILE
    try:
        info = read_json(path)
    except (OSError, ValueError) as err:
        raise LineMapError(f"{path}: unreadable ({first_line(err)})") from None
    if not isinstance(info, dict) or info.get("format") != FORMAT:
        raise LineMapError(f"{path}: not a line-map network's description")
    if info.get("classes") != list(CLASSES) or info.get("shape") != list(SHAPE):
        raise LineMapError(f"{path}: classes {info.get('classes')!r} and map shape "
                           f"{info.get('shape')!r}: this package reads {list(CLASSES)} and "
                           f"{list(SHAPE)}")
    try:
        config = LineMapNetConfig.from_dict(info.get("config") or {})
    except (LineMapError, TypeError) as err:
        raise LineMapError(f"{path}: {first_line(err)}") from None
    weights = rundir / WEIGHTS_FILE
    try:
        regular_size(weights, 4 * config.parameter_count() + WEIGHTS_OVERHEAD_BYTES)
    except (OSError, ValueError) as err:
        raise LineMapError(f"{weights}: {first_line(err)}") from None
    model = load_into(LineMapNet(config), rundir / WEIGHTS_FILE, LineMapError)
    return model.eval(), config
