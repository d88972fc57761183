"""The benches' figures (``--figures DIR``): PNG files for docs/benchmarks.md, each
with the command that made it written along its foot, so that a figure says how to
make it again. Every function takes the figures a bench has already computed (its
summary, the evaluations' metrics.json content) and draws what there is: a method, a
scope or an SNR without data is left out, not drawn as zero."""
from __future__ import annotations

import math
from pathlib import Path
import shlex
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
FAULT_CLASSES = ("inner", "outer", "rolling_element")


def figures_folder(parser, value: str | None) -> Path | None:
    """The --figures folder, created before any work (a usage error, exit 2, where it
    cannot be), so that a bench does not fail at its end for want of it."""
    if value is None:
        return None
    try:
        Path(value).mkdir(parents=True, exist_ok=True)
    except OSError as err:
        parser.error(f"--figures {value}: {err.strerror or err}")
    return Path(value)


def command_line(argv: list[str] | None = None) -> str:
    """The command that ran this bench, as a user would type it from the repository."""
    argv = sys.argv if argv is None else argv
    script = Path(argv[0]).resolve()
    shown = script.relative_to(REPO) if script.is_relative_to(REPO) else script
    return " ".join(shlex.quote(str(a)) for a in [".venv/bin/python", shown, *argv[1:]])


def _save(fig, path: Path, footer: str) -> Path:
    fig.text(0.005, 0.005, footer, fontsize=6.5, color="0.35", ha="left", va="bottom",
             wrap=True)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _snr_value(label: str) -> float | None:
    """The SNR (dB) of a bench's SNR label: "clean" is +inf; pooled labels are None."""
    if label == "clean":
        return math.inf
    head = label.split()[0]
    try:
        return float(head) if label.endswith(" dB") else None
    except ValueError:
        return None


def _snr_axis(levels) -> tuple[dict[float, float], list[float], list[str]]:
    """x position of each SNR level (ascending, clean one step right of the highest),
    and the ticks and their labels."""
    levels = sorted(set(levels))
    finite = [v for v in levels if math.isfinite(v)]
    step = (finite[-1] - finite[0]) / max(len(finite) - 1, 1) if len(finite) > 1 else 10.0
    place = {v: v if math.isfinite(v) else (finite[-1] if finite else 0.0) + step
             for v in levels}
    return place, [place[v] for v in levels], [f"{v:g}" if math.isfinite(v) else "clean"
                                               for v in levels]


def _legend(axes, **options) -> None:
    """One legend of every panel's lines (each label once), in the last panel."""
    lines = {}
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            lines.setdefault(label, handle)
    axes[-1].legend(list(lines.values()), list(lines), **options)


def _percent(value) -> float:
    return math.nan if value is None else 100.0 * float(value)


def accuracy_by_snr(summary: dict, scopes: list[str], path: Path, footer: str) -> Path | None:
    """Window accuracy (%) against SNR, one panel per scope (bench_diagnostics' parts of
    the split), one line per method."""
    methods = summary["methods"]

    def measured(scope: str) -> bool:
        return any(v is not None and not math.isnan(v) for m in methods.values()
                   for k, v in m.get("windows", {}).get(scope, {}).items()
                   if _snr_value(k) is not None)

    shown = [s for s in scopes if measured(s)]
    if not shown:
        return None
    fig, axes = plt.subplots(1, len(shown), figsize=(5.2 * len(shown), 4.0), squeeze=False,
                             sharey=True)
    for ax, scope in zip(axes[0], shown):
        curves = {}
        for name, figures in methods.items():
            by_label = figures.get("windows", {}).get(scope, {})
            points = {_snr_value(k): v for k, v in by_label.items()
                      if _snr_value(k) is not None and v is not None and not math.isnan(v)}
            if points:
                curves[name] = points
        place, ticks, labels = _snr_axis(v for points in curves.values() for v in points)
        for name, points in curves.items():
            levels = sorted(points)
            ax.plot([place[v] for v in levels], [_percent(points[v]) for v in levels], "o-",
                    label=name)
        ax.set_xticks(ticks, labels)
        ax.set(title=scope, xlabel="SNR (dB)", ylim=(0, 102))
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel(f"window accuracy (%), {summary['split']} split")
    _legend(axes[0], loc="lower right", fontsize=8)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    return _save(fig, path, footer)


def accuracy_by_width(summary: dict, scope: str, path: Path, footer: str) -> Path | None:
    """Window accuracy (%) at SNR >= 0 dB against the fault width, one panel per fault
    class, one line per method; the healthy windows' accuracy in the legend."""
    methods = summary["methods"]
    cells = {name: figures.get("by_class_width", {}).get(scope, {})
             for name, figures in methods.items()}
    classes = [c for c in FAULT_CLASSES
               if any(k.startswith(c + " ") for cell in cells.values() for k in cell)]
    if not classes:
        return None
    fig, axes = plt.subplots(1, len(classes), figsize=(4.6 * len(classes), 4.0),
                             squeeze=False, sharey=True)
    for ax, kind in zip(axes[0], classes):
        ticks = set()
        for name, cell in cells.items():
            widths = sorted((float(k.split()[1]), v) for k, v in cell.items()
                            if k.startswith(kind + " ") and v is not None)
            if widths:
                healthy = cell.get("normal 0 mm")
                label = name if healthy is None else f"{name} (healthy {_percent(healthy):.0f} %)"
                ax.plot([w for w, _ in widths], [_percent(v) for _, v in widths], "o-",
                        label=label)
                ticks.update(w for w, _ in widths)
        ax.set(title=kind.replace("_", " "), xlabel="fault width (mm)", xscale="log",
               ylim=(0, 102))
        ax.set_xticks(sorted(ticks), [f"{w:g}" for w in sorted(ticks)])
        ax.minorticks_off()
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("window accuracy (%)")
    fig.suptitle(f"by fault width at SNR >= 0 dB, {summary['split']} split, {scope}",
                 fontsize=10)
    _legend(axes[0], loc="lower right", fontsize=7)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    return _save(fig, path, footer)


def detection_limits(limits: dict[str, dict], path: Path, footer: str) -> Path | None:
    """Per method (metrics.json ``detection_limits``): the recall of each fault width
    and the false-alarm rate against SNR, with the goals (recall >= 90 %, false alarms
    <= 5 %) and the limit width reached at each SNR."""
    limits = {name: value for name, value in limits.items() if value and value.get("by_snr")}
    if not limits:
        return None
    fig, axes = plt.subplots(1, len(limits), figsize=(4.4 * len(limits), 4.2), squeeze=False,
                             sharey=True)
    for ax, (name, value) in zip(axes[0], limits.items()):
        levels = value["by_snr"]
        snr = [math.inf if v["snr_db"] == "inf" else float(v["snr_db"]) for v in levels]
        place, _, ticks = _snr_axis(snr)
        order = sorted(range(len(snr)), key=lambda i: snr[i])
        x = [place[snr[i]] for i in order]
        widths = sorted({w["width_mm"] for v in levels for w in v["widths"]})
        for width in widths:
            recall = [next((w["recall"] for w in levels[i]["widths"] if w["width_mm"] == width),
                           None) for i in order]
            ax.plot(x, [_percent(r) for r in recall], "o-", lw=1, ms=3, label=f"{width:g} mm")
        ax.plot(x, [_percent(levels[i]["false_alarm_rate"]) for i in order], "k--", lw=1.5,
                label="false alarms")
        criterion = value["criterion"]
        ax.axhline(100 * criterion["recall_at_least"], color="tab:green", lw=0.8, ls=":",
                   label=f"recall goal {100 * criterion['recall_at_least']:g} %")
        ax.axhline(100 * criterion["false_alarms_at_most"], color="tab:red", lw=0.8, ls=":",
                   label=f"false-alarm limit {100 * criterion['false_alarms_at_most']:g} %")
        reached = [levels[i]["limit_width_mm"] for i in order]
        ax.set_xticks(x, [f"{t}\n{'-' if r is None else f'{r:g} mm'}"
                          for t, r in zip(ticks, reached)], fontsize=7)
        ax.set(title=name, xlabel="SNR (dB) / detection limit", ylim=(-2, 102))
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("recall of each width, false alarms (%)")
    _legend(axes[0], loc="center right", fontsize=6.5)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    return _save(fig, path, footer)


def sim_to_real(recordings: list[dict], methods: list[str], path: Path,
                footer: str) -> Path | None:
    """Each measured recording's vote by each method (metrics.json ``recordings``): the
    share of its windows called inner race as colour, the vote and the share called
    faulty as text."""
    if not recordings:
        return None
    ids = list(dict.fromkeys(r["recording"] for r in recordings))
    true = {r["recording"]: r["true"] for r in recordings}
    cell = {(r["recording"], r["method"]): r for r in recordings}
    share = [[cell[(i, m)]["inner_share"] if (i, m) in cell else math.nan for m in methods]
             for i in ids]
    fig, ax = plt.subplots(figsize=(1.7 * len(methods) + 2.5, 0.5 * len(ids) + 1.6))
    image = ax.imshow(share, cmap="Reds", vmin=0, vmax=1, aspect="auto")
    for row, record in enumerate(ids):
        for col, method in enumerate(methods):
            r = cell.get((record, method))
            if r is not None:
                ax.text(col, row, f"{r['vote']}\nfaulty {r['faulty_share']:.2f}", ha="center",
                        va="center", fontsize=7,
                        color="white" if r["inner_share"] > 0.6 else "black")
    ax.set_xticks(range(len(methods)), methods, fontsize=8)
    ax.set_yticks(range(len(ids)), [f"{i} ({true[i]})" for i in ids], fontsize=8)
    fig.colorbar(image, ax=ax, label="share of windows called inner race")
    ax.set_title("measured recordings: each method's vote")
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    return _save(fig, path, footer)
