"""The realism report written out: as JSON (what ``diagnostics report`` renders) and
as a table for the terminal."""
from __future__ import annotations

from pathlib import Path

from ..dataset import FAULT_TYPES, DatasetError, first_line, write_json_atomic
from ..reading import read_json
from .compare import FORMAT_VERSION, KIND
from .statistics import KEY_STATISTICS, STATISTICS

REALISM_FILE = "realism.json"   # the name ``diagnostics report`` looks for in run folders
LOW_COVERAGE = 0.9              # the table lists the statistics below it first


def write_realism(report: dict, path: str | Path) -> Path:
    """Write a report (Realism.report) as JSON, atomically; returns the path."""
    path = Path(path)
    write_json_atomic(path, report)
    return path


def read_realism(path: str | Path) -> dict:
    """A realism report read back; DatasetError in one line for a file that is not one."""
    try:
        report = read_json(path)
    except (OSError, ValueError) as err:
        raise DatasetError(f"{path}: cannot read the realism report ({first_line(err)})") \
            from None
    if not (isinstance(report, dict) and report.get("kind") == KIND
            and report.get("format_version") == FORMAT_VERSION
            and isinstance(report.get("comparisons"), list)):
        raise DatasetError(f"{path}: not a realism report (datagen compare --out writes one, "
                           f"kind {KIND!r}, format_version {FORMAT_VERSION})")
    return report


def _number(value) -> str:
    """A value in about 6 characters ("-" for none)."""
    if value is None:
        return "-"
    size = abs(value)
    return f"{value:.0f}" if size >= 100 else f"{value:.1f}" if size >= 10 else f"{value:.2f}"


def _share(value) -> str:
    return "-" if value is None else f"{100 * value:.0f} %"


def shown_statistics(statistics: dict, all_statistics: bool = False) -> tuple[list[str], int]:
    """The statistics a class's table shows, in order: those covered below
    LOW_COVERAGE (least first), then KEY_STATISTICS, then (all_statistics) the rest;
    and how many it leaves out."""
    low = sorted((name for name in STATISTICS
                  if statistics[name]["coverage"] is not None
                  and statistics[name]["coverage"] < LOW_COVERAGE),
                 key=lambda name: statistics[name]["coverage"])
    rest = [name for name in (*KEY_STATISTICS, *STATISTICS) if name not in low]
    rest = list(dict.fromkeys(rest))
    shown = low + (rest if all_statistics else [n for n in rest if n in KEY_STATISTICS])
    return shown, len(STATISTICS) - len(shown)


def _class_lines(label: str, entry: dict, all_statistics: bool) -> list[str]:
    sim, meas, classifier = entry["simulated"], entry["measured"], entry["classifier"]
    auc = classifier["auc"]
    lines = [f"-- {label}: simulated {sim['windows']} windows ({sim['recordings']} "
             f"recordings), measured {meas['windows']} windows ({meas['recordings']} "
             "recordings)",
             "   classifier AUC (0.5: alike, 1: told apart): "
             + (f"{auc:.3f} ({classifier['folds']} folds grouped by recording)"
                if auc is not None else f"- ({classifier['note']})"),
             "   most separating (its own AUC, > 0.5: measured higher): "
             + ", ".join(f"{s['statistic']} {s['auc']:.2f}" for s in entry["separating"])]
    quantiles = "p1     p10    p50    p90    p99"
    lines.append(f"   {'statistic':<30} {'cover':>5} {'AUC':>5} | simulated {quantiles} "
                 f"| measured {quantiles}")
    shown, left = shown_statistics(entry["statistics"], all_statistics)
    for name in shown:
        stat = entry["statistics"][name]
        cells = [" ".join(f"{_number(side[f'p{q}']):>6}" for q in (1, 10, 50, 90, 99))
                 for side in (stat["simulated"], stat["measured"])]
        lines.append(f"   {name:<30} {_share(stat['coverage']):>5} {_number(stat['auc']):>5} "
                     f"| {'':9} {cells[0]} | {'':8} {cells[1]}")
    if left:
        lines.append(f"   ({left} more statistics covered at {100 * LOW_COVERAGE:.0f} % or "
                     "more, or undefined on a side: --all lists them, the JSON holds them all)")
    return lines


def report_table(report: dict, all_statistics: bool = False) -> str:
    """The report as text: per comparison and class, the classifier's AUC, the most
    separating statistics and a table of the statistics (shown_statistics): coverage,
    own AUC, the simulated and the measured quantiles."""
    sim = report["simulated"]
    settings = report["settings"]
    lines = [f"simulated: {sim['dataset']} ({sim['records']} records, {sim['windows']} "
             f"windows; noise {', '.join(map(str, settings['snr']))})",
             *(f"measured: {m['name']} = {m['dataset']} ({m['records']} records, "
               f"{m['windows']} windows)" for m in report["measured"]),
             f"windows of {settings['window_s']:g} s at {settings['fs_hz']:g} Hz; coverage: "
             f"the share of measured windows inside the simulated p{settings['coverage_between'][0]}"
             f"-p{settings['coverage_between'][1]}"]
    for comparison in report["comparisons"]:
        lines += ["", f"== {sim['name']} against {comparison['measured']} =="]
        for label in FAULT_TYPES:          # in the classes' order, as read back too
            if label in comparison["classes"]:
                lines += _class_lines(label, comparison["classes"][label], all_statistics)
        for label, why in comparison["classes_left_out"].items():
            lines.append(f"-- {label}: not compared ({why})")
    return "\n".join(lines)
