"""What the documentation promises: the README's tour runs as written (on a smaller
sweep), the docstrings' examples give what they show, and the API reference builds
without a warning (CI builds it here, through ``make test``)."""
import doctest
import glob
import importlib
import importlib.util
from pathlib import Path
import re
import shlex

import pytest

from datagen.cli.main import main as datagen_main
from diagnostics.cli import main as diagnostics_main

from conftest import find_cwru_dir

REPO = Path(__file__).resolve().parent.parent
# A sweep of the quick one's kinds, small enough for the tests: 16 runs of 0.4 s.
TINY_SWEEP = """
seed = 5
name = "tour"
[base]
simulation.duration_s = 0.4
simulation.settle_s = 0.05
[sweep.grid]
"operating.hp_speed_hz" = [30.0]
[sweep.random]
"fault.phase_deg" = { uniform = [0.0, 360.0] }
"operating.cage_phase_deg" = { uniform = [0.0, 360.0] }
[[sweep.group]]
name = "normal"
realizations = 4
grid = { "fault.type" = "normal" }
[[sweep.group]]
name = "inner"
realizations = 4
grid = { "fault.type" = "inner", "fault.width_mm" = 1.0, "fault.depth_mm" = 0.5 }
[[sweep.group]]
name = "outer"
realizations = 4
grid = { "fault.type" = "outer", "fault.width_mm" = 1.0, "fault.depth_mm" = 0.5, "fault.phase_deg" = -90.0 }
[[sweep.group]]
name = "rolling_element"
realizations = 4
grid = { "fault.type" = "rolling_element", "fault.width_mm" = 1.0, "fault.depth_mm" = 0.5 }
[noise]
kinds = ["white"]
snr_db = [10.0]
[split]
train = 0.5
val = 0.25
test = 0.25
"""


def tour_block(language: str) -> str:
    """The README tour's code block in ``language``."""
    text = (REPO / "README.md").read_text()
    return re.search(rf"## A five-minute tour.*?```{language}\n(.*?)```", text, re.S).group(1)


def tour_commands() -> list[list[str]]:
    """The command lines of the README's tour, in order."""
    return [shlex.split(line) for line in tour_block("sh").splitlines()
            if line.startswith(".venv/bin/")]


@pytest.mark.slow
def test_the_readme_tour_runs_as_written(tmp_path, monkeypatch, capsys):
    commands = tour_commands()
    steps = [argv[1] + (" " + argv[2] if argv[1] == "import" else "") for argv in commands]
    assert steps == ["simulate", "generate", "info", "train", "evaluate", "import cwru",
                     "evaluate", "report"]
    (tmp_path / "tiny.toml").write_text(TINY_SWEEP)
    cwru = find_cwru_dir()
    monkeypatch.chdir(tmp_path)               # the tour's data/ lands here
    entry = {".venv/bin/datagen": datagen_main, ".venv/bin/diagnostics": diagnostics_main}
    for argv in commands:
        if "cwru" in " ".join(argv) and cwru is None:
            continue                         # the measured recordings are not here
        args = []
        for arg in argv[1:]:
            arg = arg.replace("configs/quick.toml", str(tmp_path / "tiny.toml"))
            arg = arg.replace("path/to/cwru", str(cwru))
            args += sorted(glob.glob(arg)) if "*" in arg else [arg]
        assert entry[argv[0]](args) == 0, " ".join(argv)
    python = {}
    exec(tour_block("python"), python)             # the same from Python, on step 2's data
    assert python["method"].name == "features-rf"
    assert 0 <= python["report"]["alarms"]["windows"]["inner_recall"] <= 1
    assert python["result"].channels["acc_bR1_y"].shape == (12800,)
    out = capsys.readouterr().out
    tour = tmp_path / "data" / "tour"
    for written in ("paper.parquet", "paper.png", "quick/manifest.json",
                    "runs/envelope/method.json", "runs/envelope/eval-quick-test/metrics.json",
                    "report.html", "runs/features-rf/method.json"):
        assert (tour / written).is_file(), written
    assert "window accuracy" in out and "report:" in out
    if cwru is not None:
        assert (tour / "runs/envelope/eval-cwru-test/metrics.json").is_file()
        assert "measured" in (tour / "report.html").read_text().lower()


# The modules whose docstrings hold Examples blocks.
EXAMPLES = ("datagen.api", "datagen.config", "datagen.generation.generator",
            "datagen.generation.sweep", "datagen.generation.sweep_config",
            "datagen.generation.seeds", "datagen.physics.scenario",
            "datagen.dsp.spectra", "datagen.dsp.filters", "datagen.dsp.resampling",
            "datagen.dsp.angular", "datagen.dsp.kurtogram", "datagen.dsp.measurement",
            "datagen.realism.statistics",
            "diagnostics.methods")


@pytest.mark.parametrize("name", EXAMPLES)
def test_the_docstring_examples_show_what_they_give(name, monkeypatch):
    monkeypatch.chdir(REPO)
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE | doctest.ELLIPSIS)
    assert result.attempted > 0, f"{name} has no example"
    assert result.failed == 0


def test_the_api_reference_builds_without_a_warning(tmp_path):
    spec = importlib.util.spec_from_file_location("build_api", REPO / "docs" / "build_api.py")
    build_api = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(build_api)
    assert build_api.build(tmp_path) == []
    index = (tmp_path / "index.html").read_text()
    assert "datagen" in index and "diagnostics" in index
    simulate = (tmp_path / "datagen" / "api.html").read_text()
    assert "Parameters" in simulate and "Returns" in simulate and "Examples" in simulate
    for page in ("datagen/generation/generator.html", "diagnostics/api.html",
                 "diagnostics/methods/base.html", "datagen/dsp/spectra.html"):
        assert (tmp_path / page).is_file(), page
