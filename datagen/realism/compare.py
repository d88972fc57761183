"""The realism report: how the windows of a simulated dataset differ from those of
measured datasets, class by class and statistic by statistic.

Per class present on both sides (``fault_type``: normal, inner, outer,
rolling_element, cage) and per statistic (:mod:`datagen.realism.statistics`):

- the quantiles p1, p10, p50, p90, p99 of the simulated and of the measured windows
  (NaN windows left out, their count given);
- ``coverage``: the share of the measured windows inside the simulated p1-p99;
- ``auc``: the statistic's own AUC, the probability that a measured window's value
  exceeds a simulated one's (0.5: no difference; near 0 or 1: it alone tells them
  apart).

And per class, a two-sample classifier: a HistGradientBoostingClassifier on every
statistic (NaN allowed), class-balanced sample weights, its AUC between simulated and
measured windows out of fold, with the folds grouped by recording (no window of one
recording both in training and in test; StratifiedGroupKFold, seeded). 0.5: the
windows cannot be told apart; 1: every one can. It needs two recordings on each side.
Each measured dataset is compared alone and, where there are several, all together.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import pandas as pd

from ..dataset import FAULT_TYPES, DatasetError, open_dataset, split_names
from ..validation import ConfigError
from .statistics import DESCRIPTIONS, STATISTICS
from .summary import (CLASSIFIER, COVERED_BETWEEN, MAX_FOLDS, QUANTILES, classifier_auc,
                      coverage, side_summary, statistic_auc)
from .windows import (CLEAN, Windowing, channel_rule, dataset_windows, parse_snr,
                      plan_windows, read_records, select_records)

SEPARATING = 5                  # statistics listed as separating a class most
ALL_MEASURED = "all measured"
KIND, FORMAT_VERSION = "realism", 1


def compare_class(simulated: pd.DataFrame, measured: pd.DataFrame, seed: int = 0) -> dict:
    """The report of one class: windows and recordings on each side, the classifier's
    AUC, the most separating statistics and every statistic's summary.

    ``simulated`` and ``measured`` are window tables (a ``group`` column naming each
    window's recording, and the STATISTICS)."""
    stats = {}
    for name in STATISTICS:
        sim, meas = simulated[name].to_numpy(float), measured[name].to_numpy(float)
        stats[name] = {"coverage": _none_if_nan(coverage(sim, meas)),
                       "auc": _none_if_nan(statistic_auc(sim, meas)),
                       "simulated": side_summary(sim), "measured": side_summary(meas)}
    ranked = sorted((name for name in STATISTICS if stats[name]["auc"] is not None),
                    key=lambda name: -abs(stats[name]["auc"] - 0.5))
    return {
        "simulated": {"windows": len(simulated), "recordings": int(simulated["group"].nunique())},
        "measured": {"windows": len(measured), "recordings": int(measured["group"].nunique())},
        "classifier": classifier_auc(simulated[list(STATISTICS)], measured[list(STATISTICS)],
                                     simulated["group"], measured["group"], seed),
        "separating": [{"statistic": name, "auc": stats[name]["auc"]}
                       for name in ranked[:SEPARATING]],
        "statistics": stats,
    }


def _none_if_nan(value: float):
    return None if value != value else value


def compare_windows(simulated: pd.DataFrame, measured: dict[str, pd.DataFrame],
                    seed: int = 0) -> list[dict]:
    """The comparisons of simulated windows with each measured dataset's and, where
    there are several, with all of them together.

    Parameters
    ----------
    simulated : pandas.DataFrame
        Window table (fault_type, group and the STATISTICS columns).
    measured : dict of str to pandas.DataFrame
        Each measured dataset's window table, by name.
    seed : int
        The classifier's folds.

    Returns
    -------
    list of dict
        One per comparison: ``measured`` (its name), ``datasets``, ``classes`` (class ->
        :func:`compare_class`) and ``classes_left_out`` (class -> why).
    """
    sets = [(name, [name], table) for name, table in measured.items()]
    if len(measured) > 1:
        sets.append((ALL_MEASURED, list(measured), pd.concat(measured.values(),
                                                              ignore_index=True)))
    out = []
    for name, names, table in sets:
        classes, left_out = {}, {}
        for label in FAULT_TYPES:
            sim = simulated[simulated["fault_type"] == label]
            meas = table[table["fault_type"] == label]
            if sim.empty or meas.empty:
                if not (sim.empty and meas.empty):
                    left_out[label] = f"no {'simulated' if sim.empty else 'measured'} window"
                continue
            classes[label] = compare_class(sim, meas, seed)
        out.append({"measured": name, "datasets": names, "classes": classes,
                    "classes_left_out": left_out})
    return out


@dataclass(frozen=True)
class Realism:
    """A realism report: ``report``, the JSON-ready dict, and ``windows``, the
    statistics of every window compared (a row per window: side ``simulated`` or
    ``measured``, dataset, record_id, window, run_id, fault_type, channel, group, the
    STATISTICS)."""

    report: dict
    windows: pd.DataFrame


def _dataset_name(root: Path, taken: set[str]) -> str:
    """A measured dataset's name: its folder's, made unique."""
    name, k = root.name or str(root), 2
    while name in taken:
        name, k = f"{root.name}-{k}", k + 1
    taken.add(name)
    return name


def compare(simulated: str | Path, measured: Sequence[str | Path], *, fs_hz: float = 12000.0,
            window_s: float = 1.0, snr: Sequence = (CLEAN,), max_records: int | None = None,
            split: str | Sequence[str] | None = None, channels: dict[str, str] | None = None,
            seed: int = 0, workers: int | None = None, progress: bool = False) -> Realism:
    """The realism report of a simulated dataset against measured datasets.

    Parameters
    ----------
    simulated : str or Path
        The simulated dataset's folder.
    measured : sequence of str or Path
        Measured datasets' folders (``datagen import``), each compared alone and, with
        several, all together; only their records' class labels are compared by.
    fs_hz, window_s : float
        Every record is resampled to fs_hz and cut into windows of window_s seconds,
        none overlapping.
    snr : sequence
        The simulated records' noise levels: ``"clean"`` and SNRs in dB (every noise
        kind at each), or a comma-separated string of them.
    max_records : int, optional
        At most this many simulated records of each class, drawn with ``seed``.
    split : str or sequence of str, optional
        The simulated records' splits (default all).
    channels : dict, optional
        Entries of the channel rule to replace ({location or "*": channel};
        :mod:`datagen.realism.windows`).
    seed : int
        The draw of records and the classifier's folds.
    workers : int, optional
        Local worker processes for the statistics (default every core; 1: here).
    progress : bool
        Draw progress bars.

    Returns
    -------
    Realism

    Raises
    ------
    ConfigError
        A bad option (rate, window, noise level, split, channel, max_records).
    DatasetError
        A dataset missing or damaged, no simulated record left by the selection, no
        window in a dataset, no class on both sides.
    """
    windowing = Windowing(fs_hz, window_s)
    levels = parse_snr(snr)
    try:
        splits = split_names(split)
    except DatasetError as err:
        raise ConfigError(str(err)) from None
    rule = channel_rule(channels)
    if not measured:
        raise ConfigError("no measured dataset given")
    sim_data = open_dataset(simulated)
    sim_data.check_shards(digests=True)
    sim_records = select_records(read_records(sim_data, splits), levels, max_records, seed)
    if sim_records.empty:
        raise DatasetError(f"{sim_data.root}: no record at noise level "
                           + ", ".join(map(str, levels))
                           + (f" in split {'/'.join(splits)}" if splits else ""))
    # Every dataset opened and its windows planned (channels checked) before any is read.
    plans = [("simulated", sim_data.root.name, sim_data,
              plan_windows(sim_data, sim_records, windowing, channels))]
    names: set[str] = set()
    for root in map(Path, measured):
        data = open_dataset(root)
        data.check_shards(digests=True)
        plans.append(("measured", _dataset_name(data.root, names), data,
                      plan_windows(data, read_records(data), windowing, channels)))
    tables = []
    for side, name, data, records in plans:
        table = dataset_windows(data, records, windowing, workers, progress)
        table.insert(0, "dataset", name)
        table.insert(0, "side", side)
        table["group"] = name + "/" + table["run_id"].astype(str)
        tables.append(table)
    entries = [{"name": name, "dataset": str(data.root), "records": len(records),
                "windows": len(table), "channels": _counts(table["channel"])}
               for (_, name, data, records), table in zip(plans[1:], tables[1:])]
    windows = pd.concat(tables, ignore_index=True)
    sim = windows[windows["side"] == "simulated"]
    comparisons = compare_windows(
        sim, {e["name"]: windows[windows["dataset"] == e["name"]] for e in entries}, seed)
    if not any(c["classes"] for c in comparisons):
        raise DatasetError("no class has windows on both sides (simulated: "
                           + ", ".join(sorted(sim["fault_type"].unique())) + ")")
    report = {
        "kind": KIND, "format_version": FORMAT_VERSION,
        "settings": {"fs_hz": windowing.fs_hz, "window_s": windowing.window_s,
                     "window_samples": windowing.length, "snr": list(levels),
                     "max_records": max_records, "split": list(splits) if splits else None,
                     "seed": seed, "channel_rule": rule,
                     "quantiles": list(QUANTILES), "coverage_between": list(COVERED_BETWEEN),
                     "classifier": {"model": "HistGradientBoostingClassifier", **CLASSIFIER,
                                    "cv": "StratifiedGroupKFold by recording",
                                    "max_folds": MAX_FOLDS,
                                    "sample_weight": "balanced"}},
        "simulated": {"name": sim_data.root.name, "dataset": str(sim_data.root),
                      "records": len(plans[0][3]), "windows": len(sim),
                      "channels": _counts(sim["channel"])},
        "measured": entries,
        "statistics": {name: DESCRIPTIONS[name] for name in STATISTICS},
        "comparisons": comparisons,
    }
    return Realism(report, windows)


def _counts(values: pd.Series) -> dict[str, int]:
    return {str(k): int(v) for k, v in values.value_counts().sort_index().items()}

