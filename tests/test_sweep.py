"""Sweep configs: expansion, seeded sampling, splits and holdouts, validation."""
import collections
import copy
import math

import pytest

from datagen.config import ConfigError, config_dir
from datagen.generation.sweep import NoiseLevel, load_sweep, plan, plan_runs, runs_per_shard
from sweeptrees import changed


def tiny(**changes):
    """A small sweep: 2 groups, 2 speeds, seeded phases."""
    tree = {
        "seed": 5,
        "base": {"simulation": {"duration_s": 0.1, "settle_s": 0.02, "fs_hz": 12800.0}},
        "sweep": {
            "realizations": 2,
            "grid": {"operating.hp_speed_hz": [30.0, 50.0]},
            "random": {"fault.phase_deg": {"uniform": [0.0, 360.0]},
                       "operating.cage_phase_deg": {"uniform": [10.0, 20.0]}},
            "group": [
                {"name": "normal", "grid": {"fault.type": "normal"}},
                {"name": "inner", "realizations": 1,
                 "grid": {"fault.type": "inner", "fault.width_mm": [0.2, 0.5, 1.0],
                          "fault.location": ["support_right", "intermediate_left"]}},
            ],
        },
        "noise": {"kinds": ["white", "pink"], "snr_db": [10, -5]},
    }
    return changed(tree, changes)


def test_the_packaged_configs_expand_and_validate():
    quick = plan_runs(load_sweep(config_dir() / "quick.toml"))
    assert 16 <= len(quick) <= 64
    assert all(r.n_samples == 1.0 * 25600 for r in quick)     # three 8192-sample windows
    default = load_sweep(config_dir() / "default.toml")
    runs = plan_runs(default)
    types = {r.params["fault.type"] for r in runs}
    assert types == {"normal", "inner", "outer", "rolling_element"}
    inner = [r for r in runs if r.params["fault.type"] == "inner"]
    assert len({r.params["fault.width_mm"] for r in inner}) >= 5
    assert len({r.params["fault.depth_mm"] for r in inner}) >= 2
    assert len({r.params["fault.location"] for r in inner}) == 4
    speeds = {r.params["operating.hp_speed_hz"] for r in runs}
    assert min(speeds) == 20.0 and max(speeds) == 60.0
    assert len({r.params["operating.speed_ratio"] for r in runs}) >= 3
    assert min(level.snr_db for level in default.noise) == -10.0
    assert NoiseLevel("none", math.inf) in default.noise


@pytest.mark.parametrize("name, n_runs, n_machines, n_held", [
    ("randomized", 1980, 12, 3), ("cwru_like_randomized", 150, 10, 2)])
def test_the_randomized_configs_vary_everything_and_test_on_unseen_machines(name, n_runs,
                                                                            n_machines, n_held):
    result = plan(load_sweep(config_dir() / f"{name}.toml"))
    runs = result.runs
    assert len(runs) == n_runs and result.machines["count"] == n_machines
    test = {r.machine_id for r in runs if r.split == "test"}
    assert test == set(result.machines["held_out"]) and len(test) == n_held
    assert test.isdisjoint(r.machine_id for r in runs if r.split != "test")
    assert {r.params["fault.type"] for r in runs} == {"normal", "inner", "outer", "rolling_element"}
    cfgs = [r.scenario for r in runs[::37]]
    assert all(c.slip.std > 0 and c.measurement.resonances >= 1 for c in cfgs)
    assert all(c.interference.shaft_rel >= 0 and c.interference.line_hz > 0
               for c in cfgs)
    assert len({c.slip.seed for c in cfgs}) == len(cfgs)
    if name == "randomized":
        assert {c.speed.profile for c in cfgs} == {"constant", "ramp", "sine"}
        default = plan_runs(load_sweep(config_dir() / "default.toml"))
        key = ("fault.type", "fault.location", "fault.width_mm", "operating.hp_speed_hz")
        assert sorted(tuple(r.params[k] for k in key) for r in runs) == sorted(
            tuple(r.params[k] for k in key) for r in default)
        assert default[0].machine_id == "nominal"
        assert load_sweep(config_dir() / "default.toml").noise == load_sweep(
            config_dir() / f"{name}.toml").noise


def test_grid_times_realizations_in_a_fixed_order():
    runs = plan_runs(load_sweep(tiny()))
    counts = collections.Counter(r.group for r in runs)
    assert counts == {"normal": 2 * 2, "inner": 2 * 3 * 2 * 1}
    assert [r.index for r in runs] == list(range(len(runs)))
    assert runs[0].params["operating.hp_speed_hz"] == 30.0 and runs[0].realization == 0
    assert runs[1].params["operating.hp_speed_hz"] == 30.0 and runs[1].realization == 1
    inner = [r for r in runs if r.group == "inner"]
    # the last grid key varies fastest
    assert [r.params["fault.location"] for r in inner[:2]] == ["support_right", "intermediate_left"]
    assert all(r.params["fault.type"] == "normal" for r in runs if r.group == "normal")


def test_planning_is_deterministic_and_seeded():
    a, b = plan_runs(load_sweep(tiny())), plan_runs(load_sweep(tiny()))
    assert a == b
    assert len({r.run_id for r in a}) == len(a)
    phases = [r.params["fault.phase_deg"] for r in a]
    assert len(set(phases)) == len(a) and all(0 <= p <= 360 for p in phases)
    assert all(10 <= r.params["operating.cage_phase_deg"] <= 20 for r in a)
    c = plan_runs(load_sweep(tiny(), seed=6))
    assert [r.params["fault.phase_deg"] for r in c] != phases
    assert [r.params["fault.width_mm"] for r in c] == [r.params["fault.width_mm"] for r in a]


def test_a_run_does_not_depend_on_the_runs_after_it():
    full = plan_runs(load_sweep(tiny()))
    fewer = plan_runs(load_sweep(tiny(**{"sweep/grid": {"operating.hp_speed_hz": [30.0]}})))
    assert fewer[0].scenario == full[0].scenario and fewer[0].run_id == full[0].run_id
    assert fewer[0].noise_seeds == full[0].noise_seeds


def test_noise_levels_and_their_seeds():
    sweep = load_sweep(tiny())
    assert [level.label for level in sweep.noise] == [
        "clean", "white+10dB", "white-5dB", "pink+10dB", "pink-5dB"]
    runs = plan_runs(sweep)
    assert all(r.noise_seeds[0] == 0 and len(r.noise_seeds) == 5 for r in runs)
    seeds = [s for r in runs for s in r.noise_seeds[1:]]
    assert len(set(seeds)) == len(seeds) and all(0 < s < 2 ** 63 for s in seeds)


def test_a_group_factor_replaces_a_global_random_one():
    tree = tiny()
    tree["sweep"]["group"][1]["grid"]["fault.phase_deg"] = -90.0
    runs = plan_runs(load_sweep(tree))
    assert all(r.params["fault.phase_deg"] == -90.0 for r in runs if r.group == "inner")


def test_random_choice_and_loguniform():
    tree = tiny(**{"sweep/random": {
        "fault.location": {"choice": ["support_left", "support_right"]},
        "fault.depth_mm": {"loguniform": [0.001, 1.0]}}})
    runs = plan_runs(load_sweep(tree))
    assert {r.params["fault.location"] for r in runs if r.group == "normal"} <= {
        "support_left", "support_right"}
    depths = [r.params["fault.depth_mm"] for r in runs]
    assert all(0.001 <= d <= 1.0 for d in depths) and len(set(depths)) == len(depths)


def test_splits_follow_the_fractions_per_group():
    tree = tiny(**{"sweep/realizations": 10, "split": {"train": 0.6, "val": 0.2, "test": 0.2}})
    runs = plan_runs(load_sweep(tree))
    normal = collections.Counter(r.split for r in runs if r.group == "normal")
    assert normal == {"train": 12, "val": 4, "test": 4}
    assert {r.split for r in runs} == {"train", "val", "test"}


def test_holdouts_send_whole_conditions_to_test():
    tree = tiny(split={"holdout": [
        {"key": "operating.hp_speed_hz", "above": 40.0},
        {"key": "fault.location", "equals": "intermediate_left", "groups": ["inner"]}]})
    runs = plan_runs(load_sweep(tree))
    for r in runs:
        if r.params["operating.hp_speed_hz"] > 40 or (
                r.group == "inner" and r.params["fault.location"] == "intermediate_left"):
            assert r.split == "test"
    assert any(r.split == "train" for r in runs)
    width = tiny(split={"holdout": [{"key": "fault.width_mm", "in": [0.5], "groups": ["inner"]}]})
    runs = plan_runs(load_sweep(width))
    assert all(r.split == "test" for r in runs if r.group == "inner"
               and r.params["fault.width_mm"] == 0.5)


def test_runs_per_shard_bounds_the_raw_bytes():
    sweep = load_sweep(tiny(output={"max_shard_mb": 0.5}))
    runs = plan_runs(sweep)
    per_run = 1280 * 6 * 4 * 5
    assert runs_per_shard(sweep, runs, 6) == 500_000 // per_run
    assert runs_per_shard(load_sweep(tiny(output={"max_shard_mb": 0.001})), runs, 6) == 1


def _bad(tree, match):
    with pytest.raises(ConfigError, match=match) as err:
        plan_runs(load_sweep(tree))
    assert "\n" not in str(err.value)


def test_unknown_keys_are_named():
    _bad(tiny(sweeps={}), "unknown key sweep config.sweeps")
    _bad(tiny(**{"sweep/grids": {}}), "unknown key sweep.grids")
    _bad(tiny(**{"noise/level": [1]}), "unknown key noise.level")
    _bad(tiny(**{"sweep/grid": {"fault.widht_mm": [1.0]}}), "unknown scenario key 'fault.widht_mm'")
    _bad(tiny(**{"base/simulation/durations": 1.0}), "base: unknown scenario key")


def test_bad_values_are_named():
    _bad(tiny(**{"sweep/grid": {"fault.width_mm": [0.1, 30.0]}}),
         r"sweep.grid.fault.width_mm: fault.width_mm = 30.0")
    _bad(tiny(**{"sweep/random": {"fault.phase_deg": {"uniform": [10.0, 0.0]}}}), "low <= high")
    _bad(tiny(**{"sweep/random": {"fault.phase_deg": {"gaussian": [0.0, 1.0]}}}),
         "expected a table with one of")
    _bad(tiny(**{"sweep/random": {"fault.phase_deg": {"normal": [0.0, 1.0]}}}),
         r"normal = \[0.0, 1.0\]: expected \[mean, sd, low, high\]")
    _bad(tiny(**{"sweep/random": {"operating.hp_speed_hz": {"uniform": [10.0, 900.0]}}}),
         "operating.hp_speed_hz = 900.0")
    _bad(tiny(**{"sweep/realizations": 0}), "sweep.realizations = 0")
    _bad(tiny(**{"noise/kinds": ["brown"]}), "noise.kinds")
    _bad(tiny(**{"noise/snr_db": [float("inf")]}), "noise.snr_db")
    _bad(tiny(noise={"clean": False}), "no record per run")
    _bad(tiny(split={"train": 0.9}), "expected 1")
    _bad(tiny(split={"holdout": [{"key": "fault.location", "above": 1.0}]}), "not a number")
    _bad(tiny(split={"holdout": [{"key": "fault.type", "equals": "x"}]}), "fault.type = 'x'")
    _bad(tiny(split={"holdout": [{"key": "operating.hp_speed_hz"}]}), "exactly one of")
    _bad(tiny(split={"holdout": [{"key": "fault.width_mm", "equals": 0.45}]}),
         r"split.holdout\[0\]: no run has fault.width_mm equals 0.45")
    _bad(tiny(seed=-1), "seed = -1")
    _bad(tiny(output={"max_shard_mb": 0}), "output.max_shard_mb")


def test_every_scenario_is_checked_before_anything_runs():
    # a ball defect wider than the intermediate bearing's 2.38 mm ball
    tree = tiny()
    tree["sweep"]["group"][1]["grid"].update({"fault.type": "rolling_element", "fault.width_mm": [3.0]})
    _bad(tree, r"sweep.group\[inner\], run \d+: fault.width_mm = 3.0: .*not less than")
    tree["sweep"]["group"][1]["grid"].update({"fault.type": "outer", "fault.width_mm": [1.6],
                                             "fault.depth_mm": 0.005})
    _bad(tree, r"sweep.group\[inner\], run \d+: .*outer-race defect that releases no contact")


def test_identical_scenarios_are_refused():
    tree = tiny(**{"sweep/random": {}})
    _bad(tree, "same scenario")


def test_a_bad_toml_file_names_the_file(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[sweep\n")
    with pytest.raises(ConfigError, match="bad.toml"):
        load_sweep(path)
    path.write_text("[noise]\nkinds = ['grey']\n")
    with pytest.raises(ConfigError, match=r"^bad.toml: noise.kinds"):
        load_sweep(path)
    with pytest.raises(ConfigError, match="not found"):
        load_sweep(tmp_path / "missing.toml")


def test_the_parsed_tree_is_not_modified():
    tree = tiny()
    before = copy.deepcopy(tree)
    sweep = load_sweep(tree, seed=11)
    assert tree == before and sweep.tree["seed"] == 11 and sweep.seed == 11


@pytest.mark.parametrize("name, samples", [("quick.toml", 1.0 * 25600),
                                           ("cwru_like.toml", 1.0 * 48000),   # its top rate
                                           ("default.toml", 1.0 * 25600)])
def test_a_sweeps_size_is_known_before_it_is_planned(name, samples):
    from datagen.config import config_dir
    from datagen.generation.sweep import plan_runs, sweep_size
    sweep = load_sweep(config_dir() / name)
    size = sweep_size(sweep)
    if name != "default.toml":                 # planning the default's 1980 runs is slow
        assert size.runs == len(plan_runs(sweep))
    assert size.records == size.runs * len(sweep.noise)
    assert size.bytes == size.records * 6 * 4 * samples


def test_a_sweep_beyond_max_runs_or_the_free_disk_is_refused_before_anything_is_written(
        tmp_path, monkeypatch, capsys):
    import shutil
    from collections import namedtuple
    from datagen.cli.main import main
    from datagen.config import config_dir
    out = tmp_path / "never"
    quick = str(config_dir() / "quick.toml")
    assert main(["generate", quick, "--out", str(out), "--max-runs", "31"]) == 2
    err = capsys.readouterr().err.strip()
    assert "32 runs" in err and "--max-runs 31" in err and "\n" not in err
    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr(shutil, "disk_usage", lambda path: usage(10**6, 10**6 - 1000, 1000))
    assert main(["generate", quick, "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip()
    assert "GB free" in err and "\n" not in err
    assert not out.exists()


@pytest.mark.parametrize("speed", [{}, {"speed.profile": "ramp", "speed.ramp_end_factor": 1.5}])
def test_a_sweep_run_whose_lines_alias_is_refused_when_planned(speed):
    hp_hz = 150.0 if not speed else 100.0             # the ramp ends at 150 Hz
    tree = {"seed": 1, "sweep": {"realizations": 1},
            "base": {"simulation.fs_hz": 4000.0, "operating.hp_speed_hz": hp_hz,
                     "fault.type": "inner", "simulation.duration_s": 0.1, **speed}}
    with pytest.raises(ConfigError, match=r"run 0: simulation.fs_hz = 4000: 3 x BPFI = "
                                          r"2211.92 Hz \(at 150 Hz\)"):
        plan(load_sweep(tree))
