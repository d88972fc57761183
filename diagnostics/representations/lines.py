"""The lines a method may look for: every bearing of a record's machine
(``machine_bearings``), in Hz at the record's reference speed.

A record's ``bpfi_hz``, ``bearing_model`` and ``*_order`` columns belong to the
bearing at ``fault_location``: they are the ground truth, and which bearing they
describe gives the fault away (a healthy record carries support_right's). Methods
read only the machine's bearings, the same for every record of a machine whatever
its fault, and look at each of them.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
import math

from datagen.physics.bearings import LINE_NAMES, MachineBearing
from datagen.dataset import machine_of

from ..errors import WindowError

COLUMN = "machine_bearings"
SPEED_COLUMN = "hp_speed_hz"    # the reference shaft of every order


@dataclass(frozen=True)
class BearingLines:
    """One bearing's lines (Hz): its inner ring's speed (the spacing of inner-race
    sidebands), BPFI, BPFO, BSF and FTF; positions: where the machine has a
    bearing with these same lines (support_right and support_left share theirs)."""

    shaft_hz: float
    bpfi_hz: float
    bpfo_hz: float
    bsf_hz: float
    ftf_hz: float
    positions: tuple[str, ...]


@lru_cache(maxsize=4096)
def machine_lines(machine: tuple[MachineBearing, ...], reference_hz: float
                  ) -> tuple[BearingLines, ...]:
    """The distinct bearings of a machine with its reference shaft at
    ``reference_hz``, in the order it lists them; WindowError for a machine with no
    bearing or a line that is not a positive number."""
    lines: dict[tuple[float, ...], list[str]] = {}
    for bearing in machine:
        key = (bearing.inner_ring_hz(reference_hz),
               *(bearing.line_hz(name, reference_hz) for name in LINE_NAMES))
        if not all(math.isfinite(v) and v > 0 for v in key):
            raise WindowError(f"{COLUMN}: {bearing.position!r} has a line that is not a "
                              f"positive number at {SPEED_COLUMN} = {reference_hz!r}")
        lines.setdefault(key, []).append(bearing.position)
    if not lines:
        raise WindowError(f"{COLUMN}: the record lists no bearing")
    return tuple(BearingLines(*key, positions=tuple(pos)) for key, pos in lines.items())


def lines_of(row) -> tuple[BearingLines, ...]:
    """:func:`machine_lines` of one window's (or record's) metadata row."""
    return machine_lines(machine_of(row[COLUMN]), float(row[SPEED_COLUMN]))
