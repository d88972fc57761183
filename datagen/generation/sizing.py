"""How large a sweep is, from its config alone: runs, records and bytes before any
planning (the bound ``--max-runs`` checks), and how many runs a shard holds."""
from __future__ import annotations

from dataclasses import dataclass
import math
from typing import TYPE_CHECKING

from ..config import ConfigError, load_config
from .sweep_config import Sweep

if TYPE_CHECKING:
    from .planning import Run

MAX_RUNS = 100_000          # a generation of more runs needs --max-runs
BYTES_PER_SAMPLE = 4 * 6    # float32, six channels


@dataclass(frozen=True)
class SweepSize:
    """What a sweep will generate, from its config alone (before any planning): runs,
    records (runs x noise levels) and the stored samples' bytes, at the longest duration and
    highest rate the sweep names."""

    runs: int
    records: int
    bytes: int

    def describe(self) -> str:
        return (f"{self.runs} runs, {self.records} records, about "
                f"{self.bytes / 1e9:.3g} GB of samples")


def _largest(sweep: Sweep, key: str, default: float) -> float:
    """The largest value of a scenario key in the base, any grid or random range."""
    values = [sweep.base.get(key, default)]
    for group in sweep.groups:
        values += list(group.grid.get(key, []))
        if key in group.random:
            values += [v for v in group.random[key].extremes() if isinstance(v, (int, float))]
    return float(max(v for v in values if isinstance(v, (int, float))))


def sweep_size(sweep: Sweep) -> SweepSize:
    """The size of a sweep, in time and memory independent of it."""
    runs = sum(group.realizations * math.prod(len(v) for v in group.grid.values())
               for group in sweep.groups)
    defaults = load_config(None).simulation
    samples = (_largest(sweep, "simulation.duration_s", defaults.duration_s)
               * _largest(sweep, "simulation.fs_hz", defaults.fs_hz))
    stored = runs * sweep.stored_records_per_run
    return SweepSize(runs, runs * len(sweep.noise), int(stored * samples * BYTES_PER_SAMPLE))


def check_size(sweep: Sweep, max_runs: int = MAX_RUNS) -> SweepSize:
    """The sweep's size; ConfigError when it has more than max_runs runs."""
    size = sweep_size(sweep)
    if size.runs > max_runs:
        raise ConfigError(f"the sweep makes {size.describe()}: more than --max-runs "
                          f"{max_runs}; give a larger --max-runs to generate it")
    return size


def runs_per_shard(sweep: Sweep, runs: list[Run], n_channels: int) -> int:
    """How many runs a shard holds so that its records' raw float32 signals, as read,
    stay under max_shard_mb. The same in either layout: the two datasets of one sweep
    hold the same shards and row groups, so that every reader (a CNN's shuffle of the
    shards among them) sees them in the same order."""
    per_run = max(r.n_samples for r in runs) * n_channels * 4 * len(sweep.noise)
    return max(1, int(sweep.max_shard_mb * 1e6 // per_run))

