"""The benches' figures (benchmarks/figures.py, ``--figures DIR``): drawn from the
figures a bench computed, whatever parts of them there are, and none from nothing."""
import math
from pathlib import Path
import sys

import pytest

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "benchmarks"))

import figures  # noqa: E402

PNG = b"\x89PNG\r\n\x1a\n"


def summary() -> dict:
    """A bench_diagnostics summary of two methods; the second has no held-out speeds
    and one SNR without figures."""
    snr = {"clean": 0.9, "10 dB": 0.8, "0 dB": 0.6, "-6 dB": 0.4, ">=0 dB": 0.75, "all": 0.7}
    widths = {"normal 0 mm": 0.95, "inner 0.1 mm": 0.5, "inner 0.4 mm": 0.9,
              "outer 0.2 mm": 0.7, "rolling_element 0.2 mm": 0.6}
    return {"split": "test", "methods": {
        "envelope": {"windows": {"trained speeds": snr, "held-out speeds": snr},
                     "by_class_width": {"trained speeds": widths}},
        "cnn": {"windows": {"trained speeds": {**snr, "-6 dB": math.nan},
                            "held-out speeds": {k: math.nan for k in snr}},
                "by_class_width": {"trained speeds": {"inner 0.4 mm": 1.0}}}}}


def limits() -> dict:
    level = {"n_normal": 10, "widths": [{"width_mm": 0.2, "n": 5, "recall": 0.6},
                                        {"width_mm": 0.4, "n": 5, "recall": 1.0}],
             "depths": []}
    return {"criterion": {"recall_at_least": 0.9, "false_alarms_at_most": 0.05},
            "by_snr": [{**level, "snr_db": 0.0, "false_alarm_rate": 0.2, "limit_width_mm": None},
                       {**level, "snr_db": "inf", "false_alarm_rate": 0.0,
                        "limit_width_mm": 0.4}]}


def test_each_figure_is_a_png_of_what_there_is(tmp_path):
    footer = figures.command_line([str(REPO / "benchmarks" / "bench_diagnostics.py"),
                                   "--figures", "docs/figures"])
    assert footer == ".venv/bin/python benchmarks/bench_diagnostics.py --figures docs/figures"
    written = [
        figures.accuracy_by_snr(summary(), ["trained speeds", "held-out speeds", "none"],
                                tmp_path / "snr.png", footer),
        figures.accuracy_by_width(summary(), "trained speeds", tmp_path / "width.png", footer),
        figures.detection_limits({"envelope": limits(), "cnn": None}, tmp_path / "limits.png",
                                 footer),
        figures.sim_to_real([{"method": "envelope", "recording": "cwru-105", "true": "inner",
                              "vote": "inner", "inner_share": 0.9, "faulty_share": 1.0},
                             {"method": "cnn", "recording": "cwru-97", "true": "normal",
                              "vote": "normal", "inner_share": 0.0, "faulty_share": 0.1}],
                            ["envelope", "cnn"], tmp_path / "s2r.png", footer)]
    for path in written:
        assert path is not None and path.read_bytes().startswith(PNG)


@pytest.mark.parametrize("draw", [
    lambda out: figures.accuracy_by_snr({"split": "test", "methods": {"cnn": {}}},
                                        ["trained speeds"], out, ""),
    lambda out: figures.accuracy_by_width({"split": "test", "methods": {"cnn": {}}},
                                          "trained speeds", out, ""),
    lambda out: figures.detection_limits({"cnn": None}, out, ""),
    lambda out: figures.sim_to_real([], ["cnn"], out, "")])
def test_nothing_to_draw_draws_nothing(draw, tmp_path):
    assert draw(tmp_path / "none.png") is None
    assert not (tmp_path / "none.png").exists()
