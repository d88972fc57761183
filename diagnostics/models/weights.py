"""Saved weights read back: torch.load without code and without torch's warnings, and
a failed load_state_dict said in one line naming the tensor."""
from __future__ import annotations

from pathlib import Path
from typing import Any
import warnings

import torch


def load_weights(path: Path) -> Any:
    """torch.load(path, weights_only=True) with torch's own warnings silenced: a file
    it refuses (a planted pickle) is the caller's one-line refusal, nothing more."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return torch.load(path, map_location="cpu", weights_only=True)


def state_dict_problem(exc: BaseException) -> str:
    """What a failed load_state_dict found, in one line: torch's first problem (the
    tensor that does not fit, by name) and how many more there are."""
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    problems = [p.strip() for line in lines[1:] for p in line.split("\t") if p.strip()] \
        or lines[:1]
    more = f"; {len(problems) - 1} more" if len(problems) > 1 else ""
    return (problems[0].rstrip(".") if problems else type(exc).__name__)[:200] + more


def load_into(model: torch.nn.Module, path: Path, error: type[Exception]) -> torch.nn.Module:
    """model with the weights of ``path`` loaded (:func:`load_weights`); ``error`` in
    one line naming the file for one that does not read, or whose tensors do not fit
    (the first by name, :func:`state_dict_problem`)."""
    try:
        state = load_weights(path)
    except Exception as exc:  # torch raises many kinds for a corrupt file
        raise error(f"{path}: not a readable weights file ({type(exc).__name__})") from None
    try:
        model.load_state_dict(state)
    except Exception as exc:  # a state dict of another shape or kind
        raise error(f"{path}: cannot load the weights ({state_dict_problem(exc)})") from None
    return model
