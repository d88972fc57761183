"""The bearings a method may look at: a record's ``machine_bearings`` column.

A record's ``bpfi_hz``, ``order_reference_hz``, ``bearing_model`` and ``*_order``
columns belong to the bearing at ``fault_location``: they are the ground truth, and
which bearing they describe gives the fault away (a healthy record carries
support_right's). Methods read only the machine's bearings, the same for every
record of a machine whatever its fault, and look at each of them.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
import json
from typing import Mapping

from datagen.bearings import MACHINE_LINE_FIELDS
from datagen.dataset import DatasetError

COLUMN = "machine_bearings"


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


@lru_cache(maxsize=1024)
def parse_bearings(text: str) -> tuple[BearingLines, ...]:
    """The distinct bearings of a machine_bearings value, in the order it lists them."""
    try:
        entries = json.loads(text)
        lines: dict[tuple[float, ...], list[str]] = {}
        for entry in entries:
            key = tuple(float(entry[name]) for name in MACHINE_LINE_FIELDS)
            if not all(v > 0 for v in key):
                raise ValueError(f"{entry.get('position')!r} has a line that is not positive")
            lines.setdefault(key, []).append(str(entry["position"]))
    except (TypeError, ValueError, KeyError, AttributeError) as exc:
        raise DatasetError(f"{COLUMN} = {str(text)[:60]!r}: not a list of bearings with "
                           f"{', '.join(MACHINE_LINE_FIELDS)} ({exc})") from None
    if not lines:
        raise DatasetError(f"{COLUMN}: the record lists no bearing")
    return tuple(BearingLines(*key, positions=tuple(pos)) for key, pos in lines.items())


def machine_lines(row: Mapping) -> tuple[BearingLines, ...]:
    """:func:`parse_bearings` of a record's machine (``row``: its metadata)."""
    if COLUMN not in row:
        raise DatasetError(f"record {row.get('record_id')!r}: no {COLUMN} column")
    return parse_bearings(row[COLUMN])
