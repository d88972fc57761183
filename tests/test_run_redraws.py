"""A sweep's failure policy for runs (docs/generate.md): a run without a static
equilibrium, or that diverges, is drawn again from a derived seed (sweep.on_failure =
"redraw", the default), counted and recorded, so that one run never ends a sweep; or,
with "fail", every run is checked at planning and the first without an equilibrium is
refused before anything is written."""
import copy
import dataclasses

import pandas as pd
import pytest

import datagen.generation.generator as generator
from datagen.config import ConfigError, config_dir, read_toml
from datagen.dataset import describe, open_dataset, read_runs
from datagen.generation import machines
from datagen.generation.generator import RunFailed, generate
from datagen.generation.sweep import load_sweep, plan, redrawn
from datagen.physics.equilibrium import EquilibriumError

SWEEP = {
    "seed": 3,
    "base": {"simulation": {"duration_s": 0.05, "settle_s": 0.02, "fs_hz": 12800.0}},
    "sweep": {"random": {"fault.phase_deg": {"uniform": [0.0, 360.0]},
                         "slip.pocket_clearance_mm": {"uniform": [0.0, 0.2]}},
              "group": [{"name": "normal", "realizations": 3, "grid": {"fault.type": "normal"}},
                        {"name": "inner", "realizations": 3,
                         "grid": {"fault.type": "inner", "fault.width_mm": 0.5}}]},
    "noise": {"kinds": ["white"], "snr_db": [10.0]},
    "split": {"train": 0.34, "val": 0.33, "test": 0.33},
    "output": {"fault_contribution": True},
}


def without_equilibrium(monkeypatch, module, run_ids: set[str], failures: list,
                        twin_only: bool = False):
    """Patch module.simulate (or .prepare) to fail for the scenarios of run_ids (with
    twin_only, for their healthy twins only)."""
    name = "simulate" if hasattr(module, "simulate") else "prepare"
    real = getattr(module, name)
    planned = [r.scenario for r in plan(load_sweep(SWEEP)).runs if r.run_id in run_ids]

    def patched(scenario, *args, **kwargs):
        for run in planned:
            if twin_only and scenario.fault.type != "normal":
                continue
            # the run, or its healthy twin
            as_run = dataclasses.replace(scenario.fault, type=run.fault.type)
            if {**scenario.sections(), "fault": as_run} == run.sections():
                failures.append(scenario)
                raise EquilibriumError("no static equilibrium: (this run)")
        return real(scenario, *args, **kwargs)

    monkeypatch.setattr(module, name, patched)


def test_a_redraw_changes_what_the_run_draws_and_nothing_else():
    sweep = load_sweep(SWEEP)
    run = plan(sweep).runs[4]
    again = redrawn(sweep, run, 1)
    changed = {k for k in run.params if "." in k and run.params[k] != again.params[k]}
    assert changed == {"fault.phase_deg", "slip.pocket_clearance_mm", "slip.seed"}
    assert again.run_id != run.run_id and (again.index, again.split) == (run.index, run.split)
    assert again.params["fault.phase_deg"] == again.scenario.fault.phase_deg
    assert redrawn(sweep, run, 1) == again and redrawn(sweep, run, 2) != again


def test_a_run_without_equilibrium_is_drawn_again_and_recorded(tmp_path, monkeypatch, capsys):
    runs = plan(load_sweep(SWEEP)).runs
    failing = runs[4]
    failures = []
    without_equilibrium(monkeypatch, generator, {failing.run_id}, failures)
    manifest = generate(SWEEP, tmp_path / "d", workers=1, progress=False)
    assert failures                                     # the run as planned was tried
    table = read_runs(tmp_path / "d").set_index("run_index")
    again = redrawn(load_sweep(SWEEP), failing, 1)
    assert table.loc[4, "run_id"] == again.run_id and table.loc[4, "run_redraws"] == 1
    assert "no static equilibrium" in table.loc[4, "run_rejected"]
    assert (table.drop(index=4)["run_redraws"] == 0).all()
    assert table.loc[4, "fault.phase_deg"] == again.scenario.fault.phase_deg
    records = open_dataset(tmp_path / "d").read(columns=["run_id", "fault_phase_deg"])
    assert set(records["run_id"]) == set(table["run_id"])
    assert manifest["runs_redrawn"] == {"count": 1, "runs": {"4": [
        "no static equilibrium: (this run)"]}}
    assert "runs drawn again: 1 (1 draws rejected" in describe(tmp_path / "d")


def test_the_redrawn_dataset_is_the_same_after_a_resume(tmp_path, monkeypatch):
    runs = plan(load_sweep(SWEEP)).runs
    without_equilibrium(monkeypatch, generator, {runs[1].run_id}, [])
    generate(SWEEP, tmp_path / "whole", workers=1, progress=False)
    collect = generator._collect

    def one_shard_then_interrupt(root, results, *args):
        collect(root, [next(iter(results))], *args)
        raise KeyboardInterrupt

    monkeypatch.setattr(generator, "_collect", one_shard_then_interrupt)
    with pytest.raises(KeyboardInterrupt):
        generate(SWEEP, tmp_path / "resumed", workers=1, progress=False)
    monkeypatch.setattr(generator, "_collect", collect)
    generate(SWEEP, tmp_path / "resumed", workers=1, resume=True, progress=False)
    pd.testing.assert_frame_equal(read_runs(tmp_path / "whole"), read_runs(tmp_path / "resumed"))


def test_a_run_that_no_draw_can_simulate_fails_in_one_line(tmp_path, monkeypatch):
    tree = copy.deepcopy(SWEEP)
    tree["sweep"]["max_redraws"] = 2
    monkeypatch.setattr(generator, "simulate",
                        lambda *a, **k: (_ for _ in ()).throw(EquilibriumError("no eq")))
    with pytest.raises(RunFailed, match=r"^run 0 \(run_id \w+, group normal\): no eq "
                                        r"\(after 2 redraws\)$"):
        generate(tree, tmp_path / "d", workers=1, progress=False)


def test_with_on_failure_fail_a_run_without_equilibrium_is_refused_at_planning(tmp_path,
                                                                              monkeypatch):
    tree = copy.deepcopy(SWEEP)
    tree["sweep"]["on_failure"] = "fail"
    runs = plan(load_sweep(SWEEP)).runs
    without_equilibrium(monkeypatch, machines, {runs[4].run_id}, [], twin_only=True)
    with pytest.raises(ConfigError, match=r"sweep.group\[inner\], run 4 \(run_id \w+\): no "
                                          r"static equilibrium: \(this run\) \(its healthy "
                                          r"twin\); set sweep.on_failure = 'redraw'"):
        generate(tree, tmp_path / "d", workers=1, progress=False)
    assert not (tmp_path / "d").exists()


def test_a_bad_failure_policy_is_named():
    with pytest.raises(ConfigError, match=r"sweep.on_failure = 'retry': expected one of "
                                          "redraw, fail"):
        load_sweep({**SWEEP, "sweep": {**SWEEP["sweep"], "on_failure": "retry"}})


def test_every_run_of_a_population_like_sweep_has_an_equilibrium_at_planning():
    """configs/population.toml, cut to 40 machines and a tenth of its runs, every run
    and its healthy twin checked at planning (on_failure = "fail")."""
    tree = read_toml(config_dir() / "population.toml")
    tree["sweep"]["on_failure"] = "fail"
    for group in tree["sweep"]["group"]:
        group["realizations"] = max(4, group["realizations"] // 30)
    tree["machines"]["count"] = 40
    tree["split"].update(holdout_machines=4, val_machines=2)
    runs = plan(load_sweep(tree)).runs
    assert len(runs) == sum(g["realizations"] for g in tree["sweep"]["group"])
    assert len({r.machine_id for r in runs}) == 40
