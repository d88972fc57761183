"""Randomized machines and per-run seeds in sweeps (datagen.generation.machines and
.sweep): draws, dealing, held-out machines, redraws, what runs.parquet records."""
import collections
import copy
import math

import numpy as np
import pytest

from datagen.config import ConfigError, load_config
from datagen.generation.machines import STABILITY_MARGIN, rejection
from datagen import simulate
from datagen.physics.simulation import SimulationDiverged
from datagen.generation.sweep import RUN_SEEDS, load_sweep, plan, plan_runs
from sweeptrees import changed

BASE = {"simulation": {"duration_s": 0.05, "settle_s": 0.02, "fs_hz": 12800.0}}


def sweep_tree(**changes):
    """Two groups of 12 runs on 4 machines drawn around the paper's masses and springs."""
    tree = {
        "seed": 9,
        "base": copy.deepcopy(BASE),
        "sweep": {"realizations": 12,
                  "random": {"fault.phase_deg": {"uniform": [0.0, 360.0]}},
                  "group": [{"name": "normal", "grid": {"fault.type": "normal"}},
                            {"name": "inner", "grid": {"fault.type": "inner"}}]},
        "machines": {"count": 4, "random": {
            "masses.hp_disc_kg": {"uniform": [0.8, 1.2], "factor": True},
            "stiffness.support_v_n_per_m": {"loguniform": [0.5, 2.0], "factor": True},
            "catalog.JIS6306.contact_stiffness_n_per_m1p5": {
                "normal": [1.0, 0.15, 0.7, 1.3], "factor": True},
            "loads.hp_eccentricity_m": {"uniform": [1.5e-5, 1.5e-4]}}},
        "split": {"train": 0.75, "val": 0.25, "test": 0.0, "holdout_machines": 1},
    }
    return changed(tree, changes)


def test_each_machine_is_one_draw_shared_by_its_runs():
    runs = plan_runs(load_sweep(sweep_tree()))
    by_machine = collections.defaultdict(list)
    for r in runs:
        by_machine[r.machine_id].append(r)
    assert len(by_machine) == 4
    keys = ("masses.hp_disc_kg", "stiffness.support_v_n_per_m",
            "catalog.JIS6306.contact_stiffness_n_per_m1p5", "loads.hp_eccentricity_m")
    drawn = set()
    for machine_id, members in by_machine.items():
        values = {k: members[0].params[k] for k in keys}
        assert all({k: r.params[k] for k in keys} == values for r in members)
        assert all(r.params["machine_id"] == machine_id for r in members)
        assert 0.8 * 14.06 <= values["masses.hp_disc_kg"] <= 1.2 * 14.06
        assert 0.5 * 2.5e7 <= values["stiffness.support_v_n_per_m"] <= 2.0 * 2.5e7
        assert 0.7 * 13.34e9 <= values["catalog.JIS6306.contact_stiffness_n_per_m1p5"] <= 1.3 * 13.34e9
        drawn.add(tuple(values.values()))
        # dealt evenly: each machine gets 3 of each group's 12 runs
        assert collections.Counter(r.group for r in members) == {"normal": 3, "inner": 3}
    assert len(drawn) == 4
    # The draws live in the run's scenario, so the simulation uses them.
    cfg = runs[0].scenario
    assert cfg.masses.hp_disc_kg == runs[0].params["masses.hp_disc_kg"]


def test_machines_are_seeded_by_the_sweep_seed_alone():
    a, b = plan_runs(load_sweep(sweep_tree())), plan_runs(load_sweep(sweep_tree()))
    assert a == b
    other = plan_runs(load_sweep(sweep_tree(), seed=10))
    assert {r.machine_id for r in other}.isdisjoint({r.machine_id for r in a})
    # More runs per group do not change the machines drawn.
    more = plan_runs(load_sweep(sweep_tree(**{"sweep/realizations": 20})))
    assert {r.machine_id for r in more} == {r.machine_id for r in a}


def test_held_out_machines_send_every_run_to_test_and_no_other():
    runs = plan_runs(load_sweep(sweep_tree(**{"split/holdout_machines": 1})))
    test_machines = {r.machine_id for r in runs if r.split == "test"}
    seen = {r.machine_id for r in runs if r.split in ("train", "val")}
    assert len(test_machines) == 1 and test_machines.isdisjoint(seen) and len(seen) == 3
    assert all(r.split == "test" for r in runs if r.machine_id in test_machines)
    summary = plan(load_sweep(sweep_tree())).machines
    assert summary["count"] == 4 and summary["held_out"] == sorted(test_machines)


def test_validation_machines_send_every_run_to_val_and_leave_the_test_machines_alone():
    tree = sweep_tree(**{"split/holdout_machines": 1, "split/val_machines": 1,
                         "split/train": 1.0, "split/val": 0.0})
    runs = plan_runs(load_sweep(tree))
    by_split = {split: {r.machine_id for r in runs if r.split == split}
                for split in ("train", "val", "test")}
    assert [len(by_split[s]) for s in ("train", "val", "test")] == [2, 1, 1]
    assert not (by_split["val"] & by_split["train"]) and not (by_split["test"] & by_split["val"])
    before = plan_runs(load_sweep(sweep_tree(**{"split/holdout_machines": 1})))
    assert by_split["test"] == {r.machine_id for r in before if r.split == "test"}
    assert plan(load_sweep(tree)).machines["validation"] == sorted(by_split["val"])


def _unstable_tree(**changes):
    """Foundation stiffnesses up to 4000 x nominal: the casing's mode then outruns RK4's
    stability at the 78 us step of 12.8 kHz."""
    return sweep_tree(**{"machines/random": {
        "stiffness.casing_foundation_v_n_per_m": {"loguniform": [1.0, 4000.0], "factor": True}},
        "machines/count": 3, "machines/max_redraws": 50, **changes})


def test_a_draw_with_an_unstable_step_is_redrawn_and_counted():
    sweep = load_sweep(_unstable_tree())
    result = plan(sweep)
    summary = result.machines
    assert summary["redraws"] > 0
    assert summary["redraws"] == sum({r.machine_id: r.params["machine_redraws"]
                                      for r in result.runs}.values())
    reasons = [why for whys in summary["rejected"].values() for why in whys]
    assert reasons and all("unstable under RK4" in why for why in reasons)
    for r in result.runs:
        assert rejection(r.scenario, 1 / 12800) is None
    assert plan(load_sweep(_unstable_tree())).machines == summary       # seeded


def test_the_stability_check_predicts_divergence():
    """What the check rejects diverges, what it keeps runs: the foundation 1000 x stiffer
    puts the casing's mode at 35.6 kHz, which one step per 12.8 kHz sample cannot
    follow and 16 can."""
    stiff = {"stiffness.casing_foundation_v_n_per_m": 2.5e12,
             "stiffness.casing_foundation_h_n_per_m": 2.5e12,
             "simulation.fs_hz": 12800.0, "simulation.duration_s": 0.05}
    assert "unstable" in rejection(load_config(overrides=stiff), 1 / 12800)
    with pytest.raises(SimulationDiverged):
        simulate(overrides=stiff)
    finer = {**stiff, "simulation.steps_per_sample": 16}
    assert rejection(load_config(overrides=finer), 1 / (16 * 12800)) is None
    assert np.isfinite(simulate(overrides=finer).channels["acc_c_y"]).all()
    assert STABILITY_MARGIN > 1


def test_on_failure_fail_names_the_machine_and_its_draw():
    with pytest.raises(ConfigError, match=r"machines: machine \d \(draw 0\): a mode at .* Hz is "
                                          r"unstable under RK4.*stiffness.casing_foundation_v") as err:
        plan_runs(load_sweep(_unstable_tree(**{"machines/on_failure": "fail"})))
    assert "\n" not in str(err.value)
    with pytest.raises(ConfigError, match="draws rejected"):
        plan_runs(load_sweep(_unstable_tree(**{"machines/max_redraws": 0})))


@pytest.mark.parametrize("change, match", [
    ({"machines/on_failure": "retry"}, "machines.on_failure = 'retry'"),
    ({"machines/count": 0}, "machines.count = 0"),
    ({"machines/random": {}}, "machines.random: expected at least one"),
    ({"machines/random": {"masses.hp_disc_kg": {"uniform": [0.8, 1.2], "factor": "yes"}}},
     "machines.random.masses.hp_disc_kg.factor = 'yes'"),
    ({"machines/random": {"masses.hp_disc_kg": {"uniform": [0.0, 1.2], "factor": True}}},
     "masses.hp_disc_kg = 0.0"),
    ({"machines/random": {"fault.phase_deg": {"uniform": [0.0, 1.0]}}},
     "machines.random: fault.phase_deg is also swept"),
    ({"machines/random": {"fault.type": {"choice": ["inner"], "factor": True}}},
     "fault.type is not a number to scale"),
    ({"split/holdout_machines": 4},
     "split.holdout_machines \\+ split.val_machines = 4: expected fewer than machines.count"),
    ({"split/holdout_machines": 2, "split/val_machines": 2},
     "split.holdout_machines \\+ split.val_machines = 4: expected fewer than machines.count"),
    ({"machines/colour": 1}, "unknown key machines.colour"),
    # a mean far outside its bounds: every draw would land on 1.5
    ({"machines/random": {"masses.hp_disc_kg": {"normal": [100, 0.1, 0.5, 1.5],
                                                "factor": True}}},
     r"masses.hp_disc_kg.normal = \[100, 0.1, 0.5, 1.5\]: the mean lies 985 sd above high, "
     "so the draws pile up at 1.5; expected low <= mean <= high"),
])
def test_bad_machine_tables_are_one_line(change, match):
    with pytest.raises(ConfigError, match=match) as err:
        plan_runs(load_sweep(sweep_tree(**change)))
    assert "\n" not in str(err.value)
    tree = sweep_tree()
    del tree["machines"]
    with pytest.raises(ConfigError, match="split.holdout_machines \\+ split.val_machines = 1: "
                                          "expected fewer than "
                                          "machines.count \\(no \\[machines\\]\\)"):
        load_sweep(tree)


def test_a_truncated_normal_factor_stays_within_its_bounds_and_centres_on_its_mean():
    tree = sweep_tree(**{"sweep/realizations": 200, "sweep/random": {
        "slip.mean": {"normal": [0.02, 0.01, 0.0, 0.03]},
        "loads.lp_eccentricity_m": {"uniform": [0.5, 2.0], "factor": True}}})
    del tree["machines"], tree["split"]["holdout_machines"]
    runs = plan_runs(load_sweep(tree))
    slip = np.array([r.params["slip.mean"] for r in runs])
    assert slip.min() >= 0.0 and slip.max() <= 0.03
    # The truncation to [mu - 2 sd, mu + sd] pulls the mean to mu - 0.23 sd = 0.0177.
    assert slip.mean() == pytest.approx(0.0177, abs=0.0012)
    ecc = np.array([r.params["loads.lp_eccentricity_m"] for r in runs])
    assert ecc.min() >= 0.5 * 5e-5 and ecc.max() <= 2.0 * 5e-5


def test_runs_that_use_a_random_table_get_their_own_seed_for_it():
    tree = sweep_tree(**{"sweep/group": [
        {"name": "normal", "grid": {"fault.type": "normal"}},
        {"name": "inner", "grid": {"fault.type": "inner", "slip.std": 0.02,
                                   "measurement.resonances": 1}}]})
    runs = plan_runs(load_sweep(tree))
    inner = [r for r in runs if r.group == "inner"]
    normal = [r for r in runs if r.group == "normal"]
    paper = load_config(None)
    assert all(r.scenario.slip.seed == paper.slip.seed for r in normal)
    seeds = [r.scenario.slip.seed for r in inner]
    assert len(set(seeds)) == len(inner)
    assert len({r.scenario.measurement.seed for r in inner}) == len(inner)
    assert all(r.scenario.interference.seed == paper.interference.seed for r in runs)
    assert [r.params["slip.seed"] for r in normal] == [0] * len(normal)
    # runs.parquet records what each channel's chain drew (NaN where there is none).
    q = [r.params["chain_acc_bR1_y_q1"] for r in runs]
    assert all(math.isnan(v) for v, r in zip(q, runs) if r.group == "normal")
    assert all(5.0 <= v <= 40.0 for v, r in zip(q, runs) if r.group == "inner")
    # A seed the sweep sets is kept.
    tree["base"]["slip"] = {"seed": 77}
    assert {r.scenario.slip.seed for r in plan_runs(load_sweep(tree))
            if r.group == "inner"} == {77}
    assert set(RUN_SEEDS) == {"slip.seed", "measurement.seed", "interference.seed"}
