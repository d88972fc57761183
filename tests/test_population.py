"""A population sweep (configs/population.toml): many machines, few runs each, every
class on the machines of every split, the draws recorded, each fault's contribution
measured against its run without the defect, the channels a sweep stores."""
import collections
import copy
import math

import numpy as np
import pandas as pd
import pytest

from datagen.cli.main import main as datagen_main
from datagen.config import ConfigError, config_dir
from datagen.dataset import open_dataset
from datagen.generation.generator import generate
from datagen.generation.machines import deal
from datagen.generation.sweep import load_sweep, plan, sweep_size
from sweeptrees import changed

TINY = {
    "seed": 5,
    "base": {"simulation": {"duration_s": 0.05, "settle_s": 0.02, "fs_hz": 12800.0},
             "fault": {"width_mm": 0.5, "depth_mm": 0.3}},
    "sweep": {"realizations": 1,
              "random": {"fault.location": {"choice": ["support_right", "intermediate_left"]}},
              "group": [{"name": "normal", "realizations": 20, "grid": {"fault.type": "normal"}},
                        {"name": "inner", "realizations": 4, "grid": {"fault.type": "inner"}},
                        {"name": "outer", "realizations": 3, "grid": {"fault.type": "outer"}}]},
    "machines": {"count": 20, "random": {
        "operating.hp_speed_hz": {"loguniform": [20.0, 40.0]},
        "bearings.support": {"choice": ["JIS6306", "6205-2RS", "FEMTO-PRONOSTIA"]},
        "bearings.support_size_scale": {"loguniform": [0.8, 1.25]},
        "measurement.seed": {"integer": [0, 1000]}}},
    "noise": {"kinds": ["white"], "snr_db": [0.0]},
    "split": {"train": 1.0, "val": 0.0, "test": 0.0, "holdout_machines": 4, "val_machines": 2},
    "output": {"channels": ["acc_bR1_y", "acc_c_y"], "fault_contribution": True,
               "layout": "noise_at_read"},
}


def test_a_small_group_reaches_the_machines_of_every_split():
    """Fewer runs than machines: each split's machines get their share, at least one."""
    splits = ["test"] * 10 + ["val"] * 5 + [None] * 85
    machine_of = deal([100, 3, 12], 100, seed=1, machine_split=splits)
    small = machine_of[100:103]
    assert {splits[m] for m in small} == {"test", "val", None}
    mid = machine_of[103:]
    assert collections.Counter(splits[m] for m in mid) == {None: 9, "test": 2, "val": 1}
    assert len(set(mid)) == 12                       # spread, none twice
    with pytest.raises(ConfigError, match=r"sweep.group\[g\]: 2 run\(s\) cannot reach"):
        deal([2], 100, seed=1, machine_split=splits, group_names=["g"])


def test_every_class_is_on_the_machines_of_every_split():
    runs = plan(load_sweep(TINY)).runs
    present = collections.defaultdict(set)
    for r in runs:
        present[r.split].add(r.params["fault.type"])
    assert {split: kinds for split, kinds in present.items()} == {
        s: {"normal", "inner", "outer"} for s in ("train", "val", "test")}


def test_the_machine_draws_and_the_fault_contribution_are_recorded(tmp_path, capsys):
    root = tmp_path / "pop"
    generate(TINY, root, workers=1, progress=False)
    data = open_dataset(root)
    assert data.channels == ["acc_bR1_y", "acc_c_y"]
    runs = data.runs()
    assert list(runs.columns[:4]) == ["run_index", "run_id", "split", "machine_id"]
    for key in ("operating.hp_speed_hz", "bearings.support", "bearings.support_size_scale",
                "measurement.seed", "fault.location"):
        assert key in runs.columns
    assert runs["measurement.seed"].map(lambda v: isinstance(v, (int, np.integer))).all()
    healthy = runs["group"] == "normal"
    assert np.isneginf(runs.loc[healthy, "fault_contribution_db"]).all()
    faulty = runs.loc[~healthy]
    assert np.isfinite(faulty["fault_contribution_db"]).all()
    assert (faulty["fault_contribution_db"] >= faulty[[
        "fault_contribution_db_acc_bR1_y", "fault_contribution_db_acc_c_y"]].max(axis=1)).all()
    # The records of one machine share its draws.
    for _, members in runs.groupby("machine_id"):
        assert members["bearings.support"].nunique() == 1
    # What it covers, at a glance: machines per split, every draw's distribution.
    figure = tmp_path / "coverage.png"
    assert datagen_main(["info", str(root), "--coverage", "--figure", str(figure)]) == 0
    out = capsys.readouterr().out
    assert "machines per split: test 4, train 14, val 2" in out
    assert "  operating.hp_speed_hz: " in out and "  bearings.support: " in out
    assert "  fault_contribution_db: " in out
    assert "healthy records, strongest shaft-order envelope line" in out
    assert figure.stat().st_size > 10_000
    # A figure it cannot write is refused before the coverage is read, in one line.
    for bad, needle in ((tmp_path / "cov.txt", "expected a file ending in"),
                        (tmp_path, "a folder; give the figure's file name")):
        assert datagen_main(["info", str(root), "--figure", str(bad)]) == 2
        captured = capsys.readouterr()
        assert captured.out == "" and captured.err.count("\n") == 1 and needle in captured.err
    assert not (tmp_path / "cov.txt").exists()


def test_a_wider_fault_adds_more_to_its_record(tmp_path):
    tree = changed(copy.deepcopy(TINY), {
        "split": {"train": 1.0, "val": 0.0, "test": 0.0}, "sweep/random": {},
        "sweep/group": [{"name": "inner", "grid": {
            "fault.type": "inner", "fault.location": "support_right",
            "fault.width_mm": [0.05, 1.0]}}]})
    tree.pop("machines")
    root = tmp_path / "widths"
    generate(tree, root, workers=1, progress=False)
    runs = open_dataset(root).runs().sort_values("fault.width_mm")
    narrow, wide = runs["fault_contribution_db"]
    assert wide > narrow + 10


def test_the_population_is_a_thousand_machines_with_every_class_at_every_split():
    sweep = load_sweep(config_dir() / "population.toml")
    assert sweep.machines.count >= 1000
    assert sweep.holdout_machines >= 100 and sweep.val_machines >= 50
    size = sweep_size(sweep)
    assert size.runs <= 3 * sweep.machines.count          # few runs per machine
    kinds = {group.grid.get("fault.type", [None])[0] for group in sweep.groups}
    assert kinds == {"normal", "inner", "outer", "rolling_element", "cage"}
    locations = sweep.groups[0].random["fault.location"].values
    assert set(locations) == {"support_right", "support_left", "intermediate_right",
                              "intermediate_left"}
    rates = set(sweep.machines.random["simulation.fs_hz"].values)
    assert rates == {12000.0, 20000.0, 25600.0, 48000.0, 51200.0}
    speeds = sweep.machines.random["operating.hp_speed_hz"].values
    assert speeds[0] <= 5.0 and speeds[1] >= 100.0
    assert len(sweep.machines.random["bearings.support"].values) >= 17


def test_a_scaled_population_plans_every_class_on_every_split():
    """A tenth of the population sweep, planned whole (the full one plans the same way)."""
    from datagen.config import read_toml
    tree = copy.deepcopy(read_toml(config_dir() / "population.toml"))
    tree["machines"]["count"] //= 10
    tree["split"]["holdout_machines"] //= 10
    tree["split"]["val_machines"] //= 10
    for group in tree["sweep"]["group"]:
        group["realizations"] //= 10
    planned = plan(load_sweep(tree))
    frame = pd.DataFrame([{"split": r.split, "kind": r.params["fault.type"],
                           "machine": r.machine_id} for r in planned.runs])
    counts = frame.groupby(["split", "kind"]).size().unstack()
    assert counts.notna().all().all() and (counts > 0).all().all()
    assert frame["machine"].nunique() == tree["machines"]["count"]
    assert math.isclose(frame.groupby("machine").size().mean(), len(frame) / 120)
