"""The values a record's metadata columns may hold, declared once: a vocabulary for the
labels, a range for the numbers. Readers check every batch they read against it, and
``verify`` every shard, so that a shard edited to hold a NaN SNR, a noise kind
``blue`` or a negative seed (its manifest's sha256 fixed to match) is an error naming
the column, the value and the record, not a record drawn or scored wrongly.

``value_problems(batch)`` lists the problems of the columns a batch holds;
``check_values(batch, where)`` raises DatasetError with the first.
"""
from __future__ import annotations

import math

import numpy as np
import pyarrow as pa

from ..physics.faults import FAULT_TYPES
from ..physics.noise import NOISE_KINDS
from ..validation import PHASE_DEG, RATE_HZ, SEED, SNR_DB
from .errors import DatasetError
from .schema import SPLITS

CLEAN = "none"
VOCABULARY: dict[str, tuple[str, ...]] = {
    "split": SPLITS, "fault_type": FAULT_TYPES,
    "noise_kind": (CLEAN, *NOISE_KINDS)}
SNR_RANGE_DB = SNR_DB               # a noisy record's; a clean one's is +inf
_LINES = [f"{line}_{unit}" for line in ("bpfi", "bpfo", "bsf", "ftf", "fvc")
          for unit in ("hz", "order")] + [f"{line}_eff_hz" for line in ("bpfi", "bpfo", "bsf",
                                                                           "ftf")]
# column: (low, high, whether NaN means "unknown" and is allowed), bounds inclusive.
RANGES: dict[str, tuple[float, float, bool]] = {
    "fs": (*RATE_HZ, False), "n_samples": (1, 2 ** 40, False),
    "hp_speed_hz": (0.1, 2000.0, False), "lp_speed_hz": (0.0, 2000.0, True),
    "fault_width_mm": (0.0, 1000.0, True), "fault_depth_mm": (0.0, 1000.0, True),
    "fault_phase_deg": (*PHASE_DEG, True), "noise_seed": (*SEED, False),
    **{name: (0.0, 1e9, True) for name in _LINES}}


def _numbers(column: pa.Array) -> np.ndarray:
    return column.to_numpy(zero_copy_only=False).astype(np.float64)


def _first(batch: pa.RecordBatch | pa.Table, bad: np.ndarray, column: str, values,
           expected: str) -> str:
    row = int(np.flatnonzero(bad)[0])
    record = (batch.column("record_id")[row].as_py() if "record_id" in batch.schema.names
              else f"row {row}")
    return (f"record {record!r}: {column} = {values[row]!r}: expected {expected} "
            f"({int(bad.sum())} record(s) so)")


def value_problems(batch: pa.RecordBatch | pa.Table) -> list[str]:
    """One line for each metadata column of ``batch`` holding a value outside its
    vocabulary or range (nulls included), and for noise settings that do not go
    together (a clean record at a finite SNR, a noisy one at +inf)."""
    names, problems = batch.schema.names, []
    for column, words in VOCABULARY.items():
        if column in names:
            values = batch.column(column).to_pylist()
            bad = np.array([v not in words for v in values], dtype=bool)
            if bad.any():
                problems.append(_first(batch, bad, column, values, "one of " + ", ".join(words)))
    for column, (low, high, unknown) in RANGES.items():
        if column in names:
            values = _numbers(batch.column(column))
            bad = ~((values >= low) & (values <= high)) & ~(unknown & np.isnan(values))
            if bad.any():
                what = f"a number in [{low:g}, {high:g}]" + (" or NaN" if unknown else "")
                problems.append(_first(batch, bad, column, values.tolist(), what))
    if "snr_db" in names:
        snr = _numbers(batch.column("snr_db"))
        clean = (np.array([k == CLEAN for k in batch.column("noise_kind").to_pylist()])
                 if "noise_kind" in names else np.isinf(snr))
        low, high = SNR_RANGE_DB
        bad = np.where(clean, snr != math.inf, ~((snr >= low) & (snr <= high)))
        if bad.any():
            problems.append(_first(batch, bad, "snr_db", snr.tolist(),
                                   f"+inf for a clean record, a number in [{low:g}, {high:g}] "
                                   "dB for a noisy one"))
    return problems


def check_values(batch: pa.RecordBatch | pa.Table, where: str) -> None:
    """DatasetError naming ``where`` and the first problem of value_problems."""
    problems = value_problems(batch)
    if problems:
        more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
        raise DatasetError(f"{where}: {problems[0]}{more}; run datagen verify")
