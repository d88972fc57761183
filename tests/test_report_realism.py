"""The realism section of the HTML report (diagnostics.report): a realism report
(datagen compare --out) found below the run folders or given, shown per class with
its classifier's AUC and its poorly covered statistics; a file that is not one, one
line."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from datagen.dataset import DatasetError
from datagen.realism import STATISTICS, write_realism
from datagen.realism.compare import FORMAT_VERSION, KIND, compare_windows
from diagnostics.report import find_realism, realism_section


def _windows(rng, label: str, recordings: int, shift: float, prefix: str) -> pd.DataFrame:
    """Four windows per recording of standard normal statistics, the first moved by
    ``shift``."""
    values = rng.normal(size=(4 * recordings, len(STATISTICS)))
    values[:, 0] += shift
    table = pd.DataFrame(values, columns=list(STATISTICS))
    table["fault_type"] = label
    table["group"] = [f"{prefix}{i // 4}" for i in range(len(table))]
    return table


@pytest.fixture
def report() -> dict:
    """A realism report of normal and inner windows, the measured inner ones shifted
    by 8 in the first statistic, and a measured outer class with no simulated one."""
    rng = np.random.default_rng(0)
    simulated = pd.concat([_windows(rng, "normal", 8, 0.0, "s"),
                           _windows(rng, "inner", 8, 0.0, "t")], ignore_index=True)
    measured = pd.concat([_windows(rng, "normal", 4, 0.0, "m"),
                          _windows(rng, "inner", 4, 8.0, "n"),
                          _windows(rng, "outer", 2, 0.0, "o")], ignore_index=True)
    return {"kind": KIND, "format_version": FORMAT_VERSION,
            "simulated": {"name": "population_small"},
            "comparisons": compare_windows(simulated, {"cwru": measured})}


def test_the_section_shows_each_class_auc_and_its_poorly_covered_statistics(report,
                                                                             tmp_path):
    write_realism(report, tmp_path / "runs" / "rf" / "realism.json")
    found = find_realism([tmp_path / "runs"])
    assert [r["simulated"]["name"] for r in found] == ["population_small"]
    page = realism_section(found)
    assert "<b>population_small</b> against <b>cwru</b>" in page
    assert "classes not compared: outer" in page
    rows = {row.split("</td>")[0]: row for row in page.split("<tr><td>")[1:]}
    assert set(rows) == {"normal", "inner"}
    inner_auc = report["comparisons"][0]["classes"]["inner"]["classifier"]["auc"]
    assert inner_auc > 0.9 and f"{inner_auc:.3f}" in rows["inner"]
    assert f"{STATISTICS[0]} 0 %" in rows["inner"] and STATISTICS[0] not in rows["normal"]


def test_a_given_report_wins_and_none_found_gives_no_section(report, tmp_path):
    given = write_realism(report, tmp_path / "elsewhere.json")
    (tmp_path / "runs").mkdir()
    assert realism_section(find_realism([tmp_path / "runs"])) == ""
    assert len(find_realism([tmp_path / "runs"], given)) == 1
    (tmp_path / "other.json").write_text('{"kind": "evaluation"}')
    with pytest.raises(DatasetError, match="not a realism report") as err:
        find_realism([], tmp_path / "other.json")
    assert len(str(err.value).splitlines()) == 1
