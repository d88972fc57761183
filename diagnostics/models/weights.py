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
