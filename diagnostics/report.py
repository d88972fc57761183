"""One self-contained HTML report over evaluations: accuracy against SNR for every
method on one plot, confusion matrices, accuracy against severity, and example
records (waveform and envelope spectrum with BPFI marked); and, where there is one, a
realism report (``datagen compare``). Images are embedded."""
from __future__ import annotations

import base64
import html
import io
import math
from pathlib import Path

import numpy as np

from datagen.physics.bearings import machine_position
from datagen.dataset import CLASSES, FAULT_TYPES, machine_of, open_dataset, write_atomic
from datagen.dsp import demodulation_band, envelope_spectrum
from datagen.realism.output import LOW_COVERAGE, REALISM_FILE, read_realism

from .errors import MethodError
from .evaluation.split_report import EVALUATION_FILE
from .evaluation.metrics import speed_group_hz
from .representations.windows import CHANNEL_PREFERENCE
from .runfolder import read_json_table


REPORT_KEYS = ("method", "dataset", "dataset_name", "split", "windows")
REALISM_SHOWN = 8               # the poorly covered statistics a class's realism row lists


def find_evaluations(paths: list[str | Path]) -> list[dict]:
    """The metrics.json of each evaluation folder given, or found below a run folder,
    or each metrics.json given itself."""
    found = []
    for path in map(Path, paths):
        if not path.exists():
            raise MethodError(f"{path}: no such folder")
        if not (path.is_file() or path.is_dir()):
            raise MethodError(f"{path}: neither a folder nor a file (a pipe, a socket or a "
                              f"device); expected an evaluation folder or its {EVALUATION_FILE}")
        if path.is_file():
            files = [path] if path.name == EVALUATION_FILE else []
        elif (path / EVALUATION_FILE).is_file():
            files = [path / EVALUATION_FILE]
        else:
            files = sorted(path.rglob(EVALUATION_FILE))
        if not files:
            raise MethodError(f"{path}: no {EVALUATION_FILE} (run diagnostics evaluate first)")
        for file in files:
            report = read_json_table(file, "an evaluation's metrics (not a table)")
            missing = [k for k in REPORT_KEYS if k not in report]
            if missing or "overall" not in report.get("windows", {}):
                raise MethodError(f"{file}: not an evaluation's metrics (missing "
                                  + ", ".join(missing or ["windows.overall"]) + ")")
            report["_path"] = str(file)
            found.append(report)
    return found


def _snr_value(group) -> float:
    return math.inf if group in ("inf", None) else float(group)


def _png(fig) -> str:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=100, bbox_inches="tight")
    import matplotlib.pyplot as plt
    plt.close(fig)
    return "<img src='data:image/png;base64," + base64.b64encode(buffer.getvalue()).decode() + "'>"


def _label(report: dict) -> str:
    return f"{report['method']} on {report['dataset_name']} ({report['split']})"


def accuracy_by_snr(reports: list[dict]):
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 4))
    finite = []
    for report in reports:
        rows = report["windows"].get("by_snr", [])
        snr = np.array([_snr_value(r["group"]) for r in rows])
        finite += list(snr[np.isfinite(snr)])
        acc = np.array([r["accuracy"] for r in rows], dtype=float)
        order = np.argsort(snr)
        ax.plot(snr[order], acc[order], "o-", label=_label(report))
    if finite:   # the clean signal plotted to the right of the highest SNR
        clean_at = max(finite) + 5
        ax.set_xticks(sorted(set(finite)) + [clean_at])
        ax.set_xticklabels([f"{v:g}" for v in sorted(set(finite))] + ["clean"])
        for line in ax.get_lines():
            x = line.get_xdata()
            line.set_xdata(np.where(np.isfinite(x), x, clean_at))
    ax.set(xlabel="SNR (dB)", ylabel="window accuracy", ylim=(0, 1.02),
           title="accuracy against SNR")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _png(fig)


def _accuracy_against(reports: list[dict], factor: str, x_of, **axes):
    """Window accuracy of every report against the groups of its by_<factor>
    breakdown, at x = x_of(group) (groups with x None or not finite left out)."""
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 4))
    for report in reports:
        points = sorted((x, r["accuracy"]) for r in report["windows"].get(f"by_{factor}", [])
                        if (x := x_of(r["group"])) is not None and math.isfinite(x))
        if points:
            ax.plot(*zip(*points), "o-", label=_label(report))
    ax.set(ylim=(0, 1.02), **axes)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _png(fig)


def accuracy_by_severity(reports: list[dict]):
    return _accuracy_against(reports, "severity", lambda g: float(g) if float(g) > 0 else None,
                             xscale="log", xlabel="defect width (mm)",
                             ylabel="window accuracy (faulted)", title="accuracy against severity")


def accuracy_by_speed(reports: list[dict]):
    return _accuracy_against(reports, "speed", lambda g: sum(speed_group_hz(g)) / 2,
                             xlabel="HP speed (Hz; a bin at its middle)",
                             ylabel="window accuracy", title="accuracy against speed")


def confusion(report: dict):
    import matplotlib.pyplot as plt
    matrix = np.array(report["windows"]["overall"]["confusion_matrix"], dtype=float)
    shares = matrix / np.maximum(matrix.sum(axis=1, keepdims=True), 1)
    fig, ax = plt.subplots(figsize=(4, 3.4))
    ax.imshow(shares, vmin=0, vmax=1, cmap="Blues")
    for i in range(len(CLASSES)):
        for j in range(len(CLASSES)):
            ax.text(j, i, f"{int(matrix[i, j])}", ha="center", va="center",
                    color="white" if shares[i, j] > 0.5 else "black", fontsize=8)
    short = [c.replace("rolling_element", "ball") for c in CLASSES]
    ax.set(xticks=range(len(CLASSES)), yticks=range(len(CLASSES)), xticklabels=short,
           yticklabels=short, xlabel="predicted", ylabel="true", title=_label(report))
    ax.title.set_fontsize(8)
    return _png(fig)


def example_records(report: dict, channel: str | None = None, n: int = 2) -> str:
    """Waveform and envelope spectrum (BPFI harmonics marked) of inner-race records
    of the evaluated split: the cleanest and the noisiest."""
    import matplotlib.pyplot as plt
    dataset = open_dataset(report["dataset"])
    meta = dataset.read(split=report["split"])
    inner = meta[meta["fault_type"] == "inner"].sort_values("snr_db", ascending=False)
    if inner.empty:
        return "<p>No inner-race record in this split.</p>"
    picks = inner.iloc[[0, -1]] if len(inner) > 1 and n > 1 else inner.iloc[:1]
    available = dataset.channels
    trained = report.get("channels") or []
    name = channel or next((c for c in (*trained, *CHANNEL_PREFERENCE) if c in available),
                           available[0])
    figures = []
    for _, row in picks.iterrows():
        data = dataset.read(filters={"record_id": row["record_id"]}, columns=[name])
        x = np.asarray(data.iloc[0][name], dtype=float)
        fs = float(row["fs"])
        fig, (ax_t, ax_e) = plt.subplots(1, 2, figsize=(11, 3))
        shown = min(len(x), int(0.2 * fs))
        ax_t.plot(np.arange(shown) / fs * 1e3, x[:shown], lw=0.5)
        snr = "clean" if row["snr_db"] == float("inf") else f"SNR {row['snr_db']:g} dB"
        ax_t.set(xlabel="time (ms)", ylabel=f"{name} (m/s²)",
                 title=f"{row['record_id']}: width {row['fault_width_mm']:g} mm, {snr}")
        shaft = machine_position(machine_of(row["machine_bearings"]),
                                 row["fault_location"]).inner_ring_hz(row["hp_speed_hz"])
        band = demodulation_band(x, fs, 3 * (row["bpfi_hz"] + shaft))
        freqs, env = envelope_spectrum(x, fs, band)
        keep = (freqs > 0) & (freqs < 4.5 * row["bpfi_hz"])
        ax_e.plot(freqs[keep], env[keep], lw=0.7, color="k")
        for k in range(1, 5):
            ax_e.axvline(k * row["bpfi_hz"], color="tab:red", ls="--", lw=0.8,
                         label="BPFI harmonics" if k == 1 else None)
        ax_e.set(xlabel="frequency (Hz)", ylabel="squared envelope",
                 title=f"envelope spectrum in {band[0]:.0f}-{band[1]:.0f} Hz, "
                       f"BPFI = {row['bpfi_hz']:.2f} Hz")
        ax_e.legend(fontsize=8)
        figures.append(_png(fig))
    return "\n".join(figures)


def _fmt(value) -> str:
    if value is None:
        return "–"
    if isinstance(value, float):
        return f"{value:.3f}"
    return html.escape(str(value))


def summary_table(reports: list[dict]) -> str:
    head = ("<tr><th>method</th><th>dataset</th><th>split</th><th>windows</th>"
            "<th>accuracy</th><th>macro-F1</th><th>AUC inner vs rest</th>"
            "<th>record accuracy</th><th>adapted on (unlabeled)</th><th>source</th></tr>")
    rows = []
    for r in reports:
        o = r["windows"]["overall"]
        rec = r.get("records", {}).get("overall", {})
        rows.append("<tr>" + "".join(f"<td>{_fmt(v)}</td>" for v in (
            r["method"], r["dataset_name"], r["split"], o["n"], o["accuracy"], o["macro_f1"],
            o["auc_inner_vs_rest"], rec.get("accuracy"),
            (r.get("adapted_on") or {}).get("dataset", "no (sim only)"), r["_path"])) + "</tr>")
    return "<table>" + head + "".join(rows) + "</table>"


def bpfi_table(reports: list[dict]) -> str:
    rows = [r for r in reports if r.get("bpfi", {}).get("n_inner_windows")]
    if not rows:
        return ""
    body = "".join(
        "<tr>" + "".join(f"<td>{_fmt(v)}</td>" for v in (
            r["dataset_name"], r["split"], b["n_inner_windows"], b["found_rate"],
            b["median_error_hz"], b["median_error_bins"], b["within_one_bin_rate"])) + "</tr>"
        for r in rows for b in [r["bpfi"]])
    return ("<h2>Envelope method: BPFI on inner-race windows</h2><table><tr><th>dataset</th>"
            "<th>split</th><th>windows</th><th>found</th><th>median error (Hz)</th>"
            "<th>median error (bins)</th><th>within one bin</th></tr>" + body + "</table>")


def limits_section(reports: list[dict]) -> str:
    """Per evaluation and SNR: the detection limit (the smallest fault width recalled
    at >= 90 % from which every wider one is too, with <= 5 % false alarms)."""
    rows = [r for r in reports if r.get("detection_limits", {}).get("by_snr")]
    if not rows:
        return ""
    levels = sorted({str(level["snr_db"]) for r in rows for level in r["detection_limits"]["by_snr"]},
                    key=_snr_value)
    head = "".join(f"<th>SNR {html.escape(level)} dB</th>" for level in levels)
    body = []
    for r in rows:
        cells = {str(level["snr_db"]): level for level in r["detection_limits"]["by_snr"]}
        tds = []
        for level in levels:
            cell = cells.get(level)
            if cell is None:
                tds.append("<td></td>")
                continue
            width = cell["limit_width_mm"]
            alarms = cell["false_alarm_rate"]
            shown = "not reached" if width is None else f"{width:g} mm"
            tds.append(f"<td>{shown}<br><small>false alarms "
                       f"{'–' if alarms is None else f'{100 * alarms:.1f} %'}</small></td>")
        body.append(f"<tr><td>{_fmt(r['method'])}</td><td>{_fmt(r['dataset_name'])}</td>"
                    f"<td>{_fmt(r['split'])}</td>{''.join(tds)}</tr>")
    return ("<h2>Detection limits</h2><p>The smallest fault width from which every wider "
            "fault's windows are given their own class at 90 % or more, while at most 5 % "
            "of the normal windows at that SNR are called faulty.</p><table><tr><th>method"
            "</th><th>dataset</th><th>split</th>" + head + "</tr>" + "".join(body) + "</table>")


def measured_section(reports: list[dict]) -> str:
    """Per evaluation of measured recordings: each recording's vote and the shares of
    its windows called inner race and faulty, with the headline figures."""
    parts = []
    for r in reports:
        recordings = r.get("recordings")
        if not recordings:
            continue
        inner = [x for x in recordings if x["true"] == "inner"]
        healthy = [x for x in recordings if x["true"] == "normal"]
        alarms = (sum(x["faulty_share"] * x["n_windows"] for x in healthy)
                  / max(1, sum(x["n_windows"] for x in healthy))) if healthy else None
        right = sum(x["vote"] == x["true"] for x in recordings)
        head = (f"<p><b>{_fmt(r['method'])}</b> on {_fmt(r['dataset_name'])} "
                f"({_fmt(r['split'])}): inner-race recordings flagged "
                f"{sum(x['vote'] == 'inner' for x in inner)} of {len(inner)}; healthy windows "
                f"called faulty {'–' if alarms is None else f'{100 * alarms:.1f} %'}; "
                f"recordings right in {len(CLASSES)} classes {right} of {len(recordings)}.</p>")
        rows = "".join("<tr>" + "".join(f"<td>{_fmt(v)}</td>" for v in (
            _recording(x), x["true"], x["vote"], x["n_windows"], x["inner_share"],
            x["faulty_share"])) + "</tr>" for x in recordings)
        parts.append(head + "<table><tr><th>recording</th><th>true</th><th>vote</th>"
                     "<th>windows</th><th>share called inner</th><th>share called faulty"
                     "</th></tr>" + rows + "</table>")
    return "<h2>Measured data</h2>" + "".join(parts) if parts else ""


def _recording(vote: dict) -> str:
    """A recording's id in metrics.json's recordings (``record_id`` before they were
    voted per recording)."""
    return vote.get("recording", vote.get("record_id"))


def find_realism(paths: list[str | Path], given: str | Path | None = None) -> list[dict]:
    """The realism report ``given``, else every REALISM_FILE found below the folders
    in ``paths`` (datagen compare --out writes one), read back."""
    if given is not None:
        return [read_realism(given)]
    found = [file for path in map(Path, paths) if path.is_dir()
             for file in sorted(path.rglob(REALISM_FILE))]
    return [read_realism(file) for file in found]


def _realism_row(label: str, entry: dict) -> str:
    """A table row of one class of a realism comparison: its windows, its classifier's
    AUC and its REALISM_SHOWN least covered statistics below LOW_COVERAGE."""
    classifier = entry["classifier"]
    low = sorted(((name, s) for name, s in entry["statistics"].items()
                  if s["coverage"] is not None and s["coverage"] < LOW_COVERAGE),
                 key=lambda item: item[1]["coverage"])
    shown = "; ".join(f"{html.escape(name)} {100 * s['coverage']:.0f} % (simulated p10-p90 "
                      f"{s['simulated']['p10']:.1f} to {s['simulated']['p90']:.1f}, "
                      f"measured {s['measured']['p10']:.1f} to {s['measured']['p90']:.1f})"
                      for name, s in low[:REALISM_SHOWN]) or "none"
    if len(low) > REALISM_SHOWN:
        shown += f"; and {len(low) - REALISM_SHOWN} more"
    auc = _fmt(classifier["auc"] if classifier["auc"] is not None else classifier.get("note"))
    return (f"<tr><td>{_fmt(label)}</td><td>{entry['simulated']['windows']}</td>"
            f"<td>{entry['measured']['windows']}</td><td>{auc}</td>"
            f"<td><small>{shown}</small></td></tr>")


def realism_section(realism: list[dict]) -> str:
    """Per realism report, comparison and class: the classifier's AUC between
    simulated and measured windows and the statistics whose coverage is below
    LOW_COVERAGE (the least covered REALISM_SHOWN), with their p10 and p90."""
    head = ("<tr><th>class</th><th>simulated windows</th><th>measured windows</th>"
            f"<th>classifier AUC</th><th>statistics with coverage &lt; {100 * LOW_COVERAGE:.0f}"
            " %</th></tr>")
    parts = [f"<p><b>{_fmt(report['simulated']['name'])}</b> against "
             f"<b>{_fmt(comparison['measured'])}</b>; classes not compared: "
             f"{_fmt(', '.join(comparison['classes_left_out']) or 'none')}</p><table>{head}"
             + "".join(_realism_row(label, comparison["classes"][label])
                       for label in FAULT_TYPES if label in comparison["classes"]) + "</table>"
             for report in realism for comparison in report["comparisons"]]
    if not parts:
        return ""
    return ("<h2>Realism: simulated against measured windows</h2><p>The classifier's AUC "
            "tells simulated from measured windows of a class (0.5: alike, 1: told apart; "
            "folds grouped by recording); coverage: the share of measured windows inside "
            "the simulated p1-p99 (docs/realism.md).</p>" + "".join(parts))


def write_report(paths: list[str | Path], out: str | Path,
                 realism: str | Path | None = None) -> Path:
    """Gather the evaluations under ``paths`` into one HTML file at ``out``, with the
    realism report ``realism`` (default: those found below ``paths``)."""
    import matplotlib
    matplotlib.use("Agg")
    reports = find_evaluations(paths)
    realism_reports = find_realism(paths, realism)
    confusions = "".join(confusion(r) for r in reports)
    body = f"""<h1>Bearing-fault diagnosis: evaluation report</h1>
<p>Every figure names the method, the dataset and the split it was measured on; the
source column gives the metrics file (written by <code>diagnostics evaluate</code>).</p>
{summary_table(reports)}
{bpfi_table(reports)}
{limits_section(reports)}
{measured_section(reports)}
{realism_section(realism_reports)}
<h2>Accuracy against SNR</h2>{accuracy_by_snr(reports)}
<h2>Accuracy against severity</h2>{accuracy_by_severity(reports)}
<h2>Accuracy against speed</h2>{accuracy_by_speed(reports)}
<h2>Confusion matrices (windows)</h2><div>{confusions}</div>
<h2>Example records</h2>{example_records(reports[0])}"""
    page = ("<!doctype html><html><head><meta charset='utf-8'><title>diagnostics report</title>"
            "<style>body{font-family:sans-serif;max-width:1200px;margin:auto}"
            "table{border-collapse:collapse;font-size:13px}td,th{border:1px solid #ccc;"
            "padding:3px 6px}img{margin:4px}</style></head><body>" + body + "</body></html>")
    out = Path(out)
    write_atomic(out, page.encode())
    return out
