"""Properties of the config schema, the sweep format and both command lines, over
inputs hypothesis makes up: a bad one is refused in one readable line (ConfigError, or
exit code 1 or 2 with no traceback) and nothing is written; the number of examples is
bounded for CI."""
from __future__ import annotations

import contextlib
import io
import os
from pathlib import Path
import tempfile

from hypothesis import HealthCheck, given, settings, strategies as st

from datagen.cli import main as datagen_cli
from datagen.config import ConfigError, load_config
from datagen.physics.scenario import SCHEMA
from datagen.generation.sweep import load_sweep
from diagnostics import cli as diagnostics_cli

SETTINGS = settings(max_examples=40, deadline=None, derandomize=True,   # the same examples in CI
                    suppress_health_check=[HealthCheck.function_scoped_fixture,
                                           HealthCheck.too_slow])
LONGEST_LINE = 450        # the command line cuts what a message echoes (datagen.cli.runner.shown)

KEYS = [f"{section}.{key}" for section, fields in SCHEMA.items() for key in fields]
TOML_SCALARS = st.one_of(st.integers(min_value=-2**63, max_value=2**63 - 1), st.booleans(),
                         st.floats(allow_nan=True, allow_infinity=True),
                         st.text(max_size=30), st.just("x" * 2000))
TOML_VALUES = st.recursive(TOML_SCALARS, lambda inner: st.one_of(
    st.lists(inner, max_size=3), st.dictionaries(st.text(max_size=8), inner, max_size=3)),
    max_leaves=8)


def one_line(message: str) -> bool:
    """One line, short enough to read (what the command line prints)."""
    return "\n" not in message.strip() and len(message) <= LONGEST_LINE


def single_line(message: str) -> bool:
    """One line (a library's message; the command line cuts what it echoes)."""
    return "\n" not in message.strip()


@SETTINGS
@given(st.dictionaries(st.one_of(st.sampled_from(KEYS), st.text(max_size=20)), TOML_VALUES,
                       max_size=4))
def test_a_scenario_override_is_taken_or_refused_in_one_line(overrides):
    try:
        load_config(overrides=overrides)
    except ConfigError as err:
        assert single_line(str(err)), str(err)[:500]


SWEEP_PARTS = {
    "seed": st.one_of(st.integers(min_value=-5, max_value=10), TOML_SCALARS),
    "name": TOML_SCALARS,
    "base": st.dictionaries(st.sampled_from(KEYS), TOML_VALUES, max_size=2),
    "sweep": st.fixed_dictionaries({}, optional={
        "realizations": st.one_of(st.integers(min_value=-1, max_value=3), TOML_SCALARS),
        "grid": st.dictionaries(st.sampled_from(KEYS), TOML_VALUES, max_size=2),
        "random": st.dictionaries(st.sampled_from(KEYS), TOML_VALUES, max_size=2),
        "group": st.lists(st.dictionaries(st.sampled_from(["name", "grid", "realizations",
                                                           "random", "bogus"]), TOML_VALUES,
                                          max_size=3), max_size=2)}),
    "noise": st.dictionaries(st.sampled_from(["clean", "kinds", "snr_db", "x"]), TOML_VALUES,
                             max_size=3),
    "split": st.dictionaries(st.sampled_from(["train", "val", "test", "holdout"]), TOML_VALUES,
                             max_size=3),
    "output": st.dictionaries(st.sampled_from(["max_shard_mb"]), TOML_VALUES, max_size=1),
}


@SETTINGS
@given(st.fixed_dictionaries({}, optional=SWEEP_PARTS))
def test_a_sweep_config_is_taken_or_refused_in_one_line(tree):
    try:
        load_sweep(tree)
    except ConfigError as err:
        assert single_line(str(err)), str(err)[:500]


def _run(main, argv: list[str], folder: Path) -> tuple[int, str]:
    """Exit code and stderr of a command run in ``folder`` (a relative path it is
    given lands there, and counts as written)."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()), \
            contextlib.chdir(folder):
        try:
            code = main(argv)
        except SystemExit as exc:           # argparse's own refusals
            code = exc.code
    return code, err.getvalue()


def _written(folder: Path) -> list[str]:
    """Everything in folder: files, folders and the lock files beside a folder being
    written (.NAME.lock), which a refused command must not leave either."""
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


JUNK = st.one_of(st.text(max_size=12), st.sampled_from(["-1", "0", "nan", "inf", "1e999",
                                                         "x" * 500, "OUT/a", "MISSING",
                                                         "BAD_TOML", "OUT"]))
DATAGEN_ARGS = st.lists(st.one_of(st.sampled_from([
    "--out", "--plot", "--set", "--config", "--channel", "--workers", "--scheduler",
    "--connect-timeout", "--resume", "--overwrite", "--seed", "--no-progress", "--max-samples",
    "--nyquist", "--root", "--max-runs", "--layout", "FULL", "--figure", "--target-fs",
    "--window-s", "--snr"]), JUNK), max_size=6)
DIAGNOSTICS_ARGS = st.lists(st.one_of(st.sampled_from([
    "--method", "envelope", "cnn", "features-rf", "--out", "--split", "--channels", "--length",
    "--overlap", "--normalization", "--target-fs", "--samples-per-rev", "--highpass-hz",
    "--epochs", "--config", "--seed", "--overwrite", "--workers", "--scheduler"]), JUNK),
    max_size=7)


# A sweep of one short run: generate reads it, takes the lock of its --out and refuses
# there (FULL, a folder of someone else's file), before a run is planned.
TINY_SWEEP = """
seed = 1
[base]
simulation.duration_s = 0.05
[[sweep.group]]
name = "normal"
grid = { "fault.type" = "normal" }
"""


def _fill(argv: list[str], folder: Path) -> list[str]:
    """Make the placeholders real paths: inside the example's folder, a missing file, a
    file that is not TOML, a folder that is not empty and not a dataset."""
    (folder / "BAD_TOML").write_text("[[[ not toml")
    (folder / "full").mkdir(exist_ok=True)
    (folder / "full" / "theirs.txt").write_text("not a dataset")
    names = {"OUT": str(folder / "out"), "MISSING": str(folder / "missing.toml"),
             "BAD_TOML": str(folder / "BAD_TOML"), "FULL": str(folder / "full")}
    return [names.get(a, a.replace("OUT/", str(folder) + "/")) for a in argv]


def _datagen_argv(command: str, args: list[str], folder: Path) -> list[str]:
    """The command line of an example; never a long run: simulate reads a config that
    is not TOML, generate a tiny sweep into FULL (last, so that it is the --out taken),
    which it refuses with the folder's lock held."""
    if command == "simulate":
        return [command, *_fill(args, folder), "--config", str(folder / "BAD_TOML")]
    if command == "generate":
        (folder / "tiny.toml").write_text(TINY_SWEEP)
        return [command, str(folder / "tiny.toml"), *_fill(args, folder),
                "--out", str(folder / "full")]
    return [command, *_fill(args, folder)]


@SETTINGS
@given(st.sampled_from(["simulate", "generate", "info", "verify", "import", "compare"]),
       DATAGEN_ARGS)
def test_datagen_refuses_bad_arguments_in_one_line_and_writes_nothing(command, args):
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        argv = _datagen_argv(command, args, folder)
        before = _written(folder)
        code, err = _run(datagen_cli.main, argv, folder)
        assert code in (0, 1, 2), (argv, code)
        assert "Traceback" not in err, (argv, err)
        if code:
            assert one_line(err), (argv, err)
            assert _written(folder) == before, argv


@SETTINGS
@given(st.sampled_from(["train", "evaluate", "predict", "report"]), DIAGNOSTICS_ARGS)
def test_diagnostics_refuses_bad_arguments_in_one_line_and_writes_nothing(command, args):
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        argv = [command, str(folder / "nowhere")] + _fill(args, folder)
        before = _written(folder)
        code, err = _run(diagnostics_cli.main, argv, folder)
        assert code in (1, 2), (argv, code)
        assert "Traceback" not in err, (argv, err)
        assert one_line(err), (argv, err)
        assert _written(folder) == before, argv
