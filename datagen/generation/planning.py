"""A checked sweep in, its runs out: each run's scenario drawn and checked once, with
its run_id, split, noise seeds and machine (the format and the spawn keys:
:mod:`datagen.generation.sweep`).

A run's values are its grid point and its draws on top of the sweep's base, each
checked against its key as it is set (:func:`~datagen.physics.scenario.with_values`),
then the machine's; the scenario checks the rules across keys once, when it is built.
The derived seeds of all runs are hashed at once (:mod:`.seeds`); what runs.parquet
derives from a run's draws (each channel's chain, the distractor's order) is computed
once for each distinct draw, so that runs sharing a machine share it.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
import functools
import gc
import hashlib
import itertools
import json
from json.encoder import encode_basestring_ascii
import math
from typing import Any, Callable

import numpy as np

from ..config import ConfigError, load_config
from ..dataset import CLASSES, SPLITS
from ..physics.measurement import chains
from ..physics.model import build_model
from ..physics.scenario import Scenario, checked_values, with_values
from ..physics.simulation import run_distractor_order
from ..progress import progress_bar
from .machines import Machine, deal, draw_machine, held_out, run_rejection, summary
from .seeds import derived_seeds
from .sweep_config import RUN_SEEDS, Group, Sweep

# runs.parquet's columns of a run's machine, and the prefix and name of what is derived
# from a run's draws (each channel's chain, the distractor's order).
MACHINE_COLUMNS = ("machine_index", "machine_id", "machine_redraws")
CHAIN_PREFIX, DISTRACTOR_COLUMN = "chain_", "interference_distractor_order"
# How long planning runs before its progress bar shows (s).
PROGRESS_DELAY_S = 0.5


@dataclass(frozen=True)
class Run:
    """One simulation: its checked ``scenario``.

    params: the value of every swept key in the scenario (runs.parquet's row);
    noise_seeds: one per noise level of the sweep (0 for the clean record);
    machine_id: the machine it runs on ("nominal": the paper's).
    """

    index: int
    run_id: str
    group: str
    realization: int
    scenario: Scenario
    split: str
    noise_seeds: tuple[int, ...]
    params: dict[str, Any]
    machine_id: str = "nominal"

    @property
    def n_samples(self) -> int:
        """Samples of each of its records."""
        return self.scenario.simulation.n_samples


@dataclass(frozen=True)
class Plan:
    """A sweep's runs and, with ``[machines]``, the manifest's account of its machines
    (datagen.generation.machines.summary)."""

    runs: list[Run]
    machines: dict | None


@dataclass
class _Draft:
    """A run before its machine: its group and its values on top of the base
    (checked: grid point, draws, derived seeds)."""

    group: Group
    realization: int
    values: dict[str, Any]

    def section(self, start: dict[str, Any], name: str) -> Any:
        """Its section ``name``: the start's with its values for it set."""
        prefix = name + "."
        change = {k: v for k, v in self.values.items() if k.startswith(prefix)}
        return with_values(start, change)[name] if change else start[name]


def _start(sweep: Sweep) -> tuple[dict[str, Any], dict[str, Any], Scenario]:
    """The sweep's base checked, the sections of the paper case with it set, and the
    paper case."""
    defaults = load_config(None)
    base = checked_values(sweep.base)
    return base, with_values(defaults.sections(), base), defaults


_JSON = {float: float.__repr__, int: int.__repr__, str: encode_basestring_ascii,
         bool: lambda value: "true" if value else "false"}


def _json_items(values: dict[str, Any]) -> dict[str, str]:
    """Each item of ``values`` as ``json.dumps(values, sort_keys=True)`` writes it
    (``"key": value``), so that the items a machine or the base share between runs
    are written once."""
    out = {}
    for key, value in values.items():
        write = _JSON.get(type(value))
        text = (json.dumps(value) if write is None
                or (type(value) is float and not math.isfinite(value)) else write(value))
        out[key] = _json_key(key) + text
    return out


@functools.lru_cache(maxsize=4096)
def _json_key(key: str) -> str:
    return f"{encode_basestring_ascii(key)}: "


def _run_id(items: dict[str, str], order: list[str] | None = None) -> str:
    """16 hex digits of the SHA-256 of the scenario: its overrides as canonical JSON
    (``json.dumps(overrides, sort_keys=True)``, from their :func:`_json_items`;
    ``order``: their keys sorted, where the caller knows them)."""
    text = "{" + ", ".join([items[key] for key in order or sorted(items)]) + "}"
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _drawn(sweep: Sweep, group: Group, point: dict, index: int, attempt: int) -> dict:
    """The grid point and random draws of run ``index`` (checked); ``attempt`` > 0: its
    redraw of that number, from spawn key (7, index, attempt) instead of (0, index)."""
    draws_key = (0, index) if attempt == 0 else (7, index, attempt)
    rng = np.random.default_rng(np.random.SeedSequence(sweep.seed, spawn_key=draws_key))
    return checked_values({**point, **{k: f.draw(rng) for k, f in group.random.items()}})


def _unseeded(sweep: Sweep, drafts: list[_Draft], defaults: Scenario,
              start: dict[str, Any]) -> list[tuple[int, int]]:
    """(draft, j) for each random table j of RUN_SEEDS that a draft uses (it differs
    from the paper's, seed aside) and neither the base nor its values seed."""
    out = []
    for j, key in enumerate(RUN_SEEDS):
        if key in sweep.base:
            continue
        section, name = key.split(".")
        default = vars(getattr(defaults, section))

        def in_use(table: Any) -> bool:
            return {**vars(table), name: default[name]} != default
        base_uses = in_use(start[section])
        for d, draft in enumerate(drafts):
            table = draft.section(start, section)
            if key not in draft.values and (base_uses if table is start[section]
                                            else in_use(table)):
                out.append((d, j))
    return out


def _seed(sweep: Sweep, drafts: list[_Draft], spawn: Callable[[int, int], tuple],
          defaults: Scenario, start: dict[str, Any]) -> None:
    """Give each draft a derived seed for every random table it uses unseeded, from
    ``spawn(draft, j)``."""
    wanted = _unseeded(sweep, drafts, defaults, start)
    if not wanted:
        return
    seeds = derived_seeds(sweep.seed, np.array([spawn(d, j) for d, j in wanted]))
    given: dict[int, dict[str, int]] = {}
    for (d, j), seed in zip(wanted, seeds.tolist()):
        given.setdefault(d, {})[RUN_SEEDS[j]] = seed
    for d, values in given.items():
        drafts[d].values.update(values)


def _checked(where: str, sections: dict[str, Any]) -> Scenario:
    """The scenario of these sections, its rules across keys checked (ConfigError
    naming ``where``)."""
    try:
        return Scenario(**sections)
    except ConfigError as err:
        raise ConfigError(f"{where}: {err}") from None


def _draw_machines(sweep: Sweep, drafts: list[_Draft], start: dict[str, Any], held: set[int],
                   validating: set[int]) -> tuple[list[Machine], list[int]]:
    """The machines of the sweep and the machine of each draft run, every group dealt
    over the machines of every split."""
    spec = sweep.machines
    sizes = [sum(1 for d in drafts if d.group.name == g.name) for g in sweep.groups]
    split_of = ["test" if m in held else "val" if m in validating else None
                for m in range(spec.count)]
    machine_of = deal(sizes, spec.count, sweep.seed, split_of, [g.name for g in sweep.groups])
    steps = [0.0] * spec.count
    for draft, m in zip(drafts, machine_of):
        steps[m] = max(steps[m], draft.section(start, "simulation").step_s)
    machines = [draw_machine(spec, sweep.seed, m, sweep.base, steps[m] or 1e-6)
                for m in range(spec.count)]
    return machines, machine_of


def _check_classes(splits: list[str], fault_types: list[str]) -> None:
    """ConfigError unless every diagnosed class of the sweep's runs is in every split
    that holds runs (machines held out whole must show every class)."""
    present = {split: set() for split in splits}
    for split, kind in zip(splits, fault_types):
        present[split].add(kind)
    wanted = {kind for kind in fault_types if kind in CLASSES}
    for split in SPLITS:
        missing = sorted(wanted - present.get(split, wanted))
        if missing:
            raise ConfigError(f"split {split}: no {missing[0]} run among its machines' runs; "
                              "give that class more runs, or hold out fewer machines")


class _Derived:
    """runs.parquet's columns derived from a run's scenario: what each channel's chain
    drew and the order of its distractor, each computed once for each distinct
    measurement (at its rate) and interference (with the bearings and speed ratio)."""

    def __init__(self) -> None:
        self._chains: dict = {}
        self._columns: dict = {}

    def __call__(self, scenario: Scenario) -> dict[str, float]:
        """The columns (the same dict for runs that draw the same)."""
        rate = scenario.simulation.internal_fs_hz
        chain_key = (scenario.measurement, rate)
        if chain_key not in self._chains:
            drawn = chains(scenario.measurement, rate) or {}
            self._chains[chain_key] = {f"{CHAIN_PREFIX}{name}_{k}": value
                                       for name, chain in drawn.items()
                                       for k, value in chain.as_dict().items()}
        i, fit = scenario.interference, scenario.bearings
        if not (i.distractor_rel > 0 or i.distractor_modulation > 0):
            return self._chains[chain_key]
        key = (chain_key, i, scenario.operating.speed_ratio, fit,
               scenario.catalog[fit.support], scenario.catalog[fit.intermediate])
        if key not in self._columns:
            order = run_distractor_order(scenario, build_model(scenario))
            self._columns[key] = {**self._chains[chain_key], DISTRACTOR_COLUMN: order}
        return self._columns[key]


def _value_in(sections: dict[str, Any], key: str) -> Any:
    """The value of a scenario key in scenario sections (:meth:`Scenario.sections`)."""
    section, _, name = key.partition(".")
    if section == "catalog":
        entry, _, name = name.partition(".")
        return getattr(sections["catalog"][entry], name)
    return getattr(sections[section], name)


def plan_runs(sweep: Sweep) -> list[Run]:
    """Every run of the sweep, checked, with its run_id, split, noise seeds and machine."""
    return plan(sweep).runs


def plan(sweep: Sweep, progress: bool = False) -> Plan:
    """:func:`plan_runs` and the sweep's machines.

    Parameters
    ----------
    sweep : Sweep
        A sweep as :func:`~datagen.generation.sweep_config.load_sweep` gives it.
    progress : bool
        A progress bar on stderr while it plans, once that takes longer than
        PROGRESS_DELAY_S.

    Returns
    -------
    Plan
    """
    # Planning builds a few objects a run and no cycles: the cyclic collector would
    # only walk them again and again as they grow (a third of the time, unchecked).
    collecting = gc.isenabled()
    gc.disable()
    try:
        return _plan(sweep, progress)
    finally:
        if collecting:
            gc.enable()


def _plan(sweep: Sweep, progress: bool) -> Plan:
    base, start, defaults = _start(sweep)
    n = sum(g.realizations * math.prod(len(v) for v in g.grid.values()) for g in sweep.groups)
    with progress_bar(total=n, desc="plan", unit="run", show=progress,
                      delay=PROGRESS_DELAY_S) as bar:
        drafts = []
        for group in sweep.groups:
            keys = list(group.grid)
            for values in itertools.product(*(group.grid[k] for k in keys)):
                for realization in range(group.realizations):
                    where = f"sweep.group[{group.name}], run {len(drafts)}"
                    try:
                        drawn = _drawn(sweep, group, dict(zip(keys, values)), len(drafts), 0)
                    except ConfigError as err:
                        raise ConfigError(f"{where}: {err}") from None
                    drafts.append(_Draft(group, realization, drawn))
                    bar.update()
        _seed(sweep, drafts, lambda d, j: (3, d, j), defaults, start)
        machines, machine_of, held, validating = [], [None] * n, set(), set()
        if sweep.machines is not None:
            bar.set_description_str("plan: machines")
            held, validating = held_out(sweep.machines.count, sweep.holdout_machines,
                                        sweep.seed, sweep.val_machines)
            machines, machine_of = _draw_machines(sweep, drafts, start, held, validating)
        bar.reset(total=n)
        bar.set_description_str("plan: check")
        scenarios, run_ids, keys = _placed(sweep, drafts, base, start, machines, machine_of,
                                           bar)
    swept = list(dict.fromkeys(itertools.chain(
        sweep.base, *(list(g.grid) + list(g.random) for g in sweep.groups),
        [k for k in RUN_SEEDS if k in keys],
        sweep.machines.random if sweep.machines else ())))
    splits = assign_splits(sweep, [(d.group.name, s) for d, s in zip(drafts, scenarios)],
                           ["test" if m in held else "val" if m in validating else None
                            for m in machine_of])
    if held or validating:
        _check_classes(splits, [s.fault.type for s in scenarios])
    derived = _Derived()
    chain_values = [derived(s) for s in scenarios]
    chain_keys = list(dict.fromkeys(itertools.chain(*chain_values)))
    noise = [k for k, level in enumerate(sweep.noise) if level.kind != "none"]
    noise_seeds = derived_seeds(sweep.seed, [(1, i, k) for i in range(n) for k in noise]
                                ).reshape(n, len(noise)) if noise and n else None
    start_values = {key: _value_in(start, key) for key in swept}
    machine_values = [checked_values(m.values) for m in machines]
    runs, seen, padded = [], {}, {}
    for index, (draft, scenario, split) in enumerate(zip(drafts, scenarios, splits)):
        run_id = run_ids[index]
        if run_id in seen:
            raise ConfigError(f"sweep.group[{draft.group.name}]: runs {seen[run_id]} and "
                              f"{index} are the same scenario; add a random factor or set "
                              "realizations = 1")
        seen[run_id] = index
        machine = machines[machine_of[index]] if machines else None
        values = {**start_values, **draft.values, **(machine_values[machine.index] if machine
                                                       else {})}
        params = {key: values[key] for key in swept}
        if machine is not None:
            params.update(dict(zip(MACHINE_COLUMNS, (machine.index, machine.machine_id,
                                                     machine.redraws))))
        columns = chain_values[index]
        if id(columns) not in padded:
            padded[id(columns)] = {k: columns.get(k, math.nan) for k in chain_keys}
        params.update(padded[id(columns)])
        seeds = iter(() if noise_seeds is None else noise_seeds[index].tolist())
        runs.append(Run(
            index=index, run_id=run_id, group=draft.group.name, realization=draft.realization,
            scenario=scenario, split=split,
            noise_seeds=tuple(0 if level.kind == "none" else next(seeds)
                              for level in sweep.noise),
            params=params, machine_id="nominal" if machine is None else machine.machine_id))
    if sweep.runs_on_failure == "fail":
        _check_runs(runs, sweep.fault_contribution)
    return Plan(runs, summary(machines, held, validating) if machines else None)


def _placed(sweep: Sweep, drafts: list[_Draft], base: dict, start: dict,
            machines: list[Machine], machine_of: list, bar
            ) -> tuple[list[Scenario], list[str], set[str]]:
    """Each draft's scenario on its machine (checked), its run_id (of its overrides:
    the base's values, the draft's and the machine's, in that order of precedence)
    and the keys that any run's overrides set."""
    checked = [checked_values(m.values) for m in machines]
    on_machine = [with_values(start, values) for values in checked]
    base_items, machine_items = _json_items(base), [_json_items(m.values) for m in machines]
    scenarios, run_ids, orders = [], [], {}
    for index, (draft, m) in enumerate(zip(drafts, machine_of)):
        where = f"sweep.group[{draft.group.name}], run {index}"
        items = {**base_items, **_json_items(draft.values)}
        if m is None:
            sections = with_values(start, draft.values)
        else:
            own = {k: v for k, v in draft.values.items() if k not in checked[m]}
            sections = with_values(on_machine[m], own)
            where += f", machine {m}"
            items.update(machine_items[m])
        # Runs of a group on a machine set the same keys: sorted once.
        shape = (m, tuple(draft.values))
        if shape not in orders:
            orders[shape] = sorted(items)
        run_ids.append(_run_id(items, orders[shape]))
        scenarios.append(_checked(where, sections))
        bar.update()
    return scenarios, run_ids, {key for order in orders.values() for key in order}


def _check_runs(runs: list[Run], twins: bool) -> None:
    """With sweep.on_failure = "fail": ConfigError naming the first run (or, with
    ``twins``, its healthy twin) without a static equilibrium."""
    for run in runs:
        why = run_rejection(run.scenario, twin=twins)
        if why is not None:
            machine = "" if run.machine_id == "nominal" else f", machine {run.machine_id}"
            raise ConfigError(f"sweep.group[{run.group}], run {run.index} (run_id {run.run_id}"
                              f"{machine}): {why}; set sweep.on_failure = 'redraw' to draw it "
                              "again")


def redrawn(sweep: Sweep, run: Run, attempt: int) -> Run:
    """Run ``run`` drawn again, its redraw number ``attempt`` (>= 1): its group's random
    factors and its derived seeds drawn anew (spawn keys (7, index, attempt) and (8,
    index, attempt, j)), its base, grid point and machine kept, its run_id and
    runs.parquet row made to match. The same run where nothing of it is drawn."""
    group = next(g for g in sweep.groups if g.name == run.group)
    base, start, defaults = _start(sweep)
    where = f"sweep.group[{group.name}], run {run.index}, redraw {attempt}"
    try:
        drawn = _drawn(sweep, group, {key: run.scenario.get(key) for key in group.grid},
                       run.index, attempt)
    except ConfigError as err:
        raise ConfigError(f"{where}: {err}") from None
    draft = _Draft(group, run.realization, drawn)
    _seed(sweep, [draft], lambda d, j: (8, run.index, attempt, j), defaults, start)
    machine = ({} if sweep.machines is None
               else {key: run.scenario.get(key) for key in sweep.machines.random})
    overrides = {**base, **draft.values, **machine}
    scenario = _checked(where, with_values(start, {**draft.values, **machine}))
    derived = _Derived()(scenario)
    params = {key: value if key in MACHINE_COLUMNS
              else derived.get(key, math.nan) if key.startswith(CHAIN_PREFIX)
              or key == DISTRACTOR_COLUMN else scenario.get(key)
              for key, value in run.params.items()}
    return dataclasses.replace(run, run_id=_run_id(_json_items(overrides)), scenario=scenario,
                               params=params)


def assign_splits(sweep: Sweep, runs: list[tuple[str, Scenario]],
                  machine_split: list[str | None] | None = None) -> list[str]:
    """Split of each (group name, checked scenario): runs that a holdout matches go to
    test, runs whose machine is held out go to its split (``machine_split``: test or
    val, None for a machine that is not); the others of each group are shuffled
    (seeded) and cut by the fractions. A holdout that matches no run is a ConfigError
    (a typo would silently hold nothing out)."""
    fixed = machine_split or [None] * len(runs)
    held = [split is not None for split in fixed]
    for i, h in enumerate(sweep.holdouts):
        if not any(h.matches(name, cfg) for name, cfg in runs):
            raise ConfigError(f"split.holdout[{i}]: no run has {h.key} {h.op} {h.value!r}"
                              + ("" if h.groups is None else f" in {', '.join(h.groups)}"))
    out = [split or "test" for split in fixed]
    members: dict[str, list[int]] = {group.name: [] for group in sweep.groups}
    for i, (name, cfg) in enumerate(runs):
        if not held[i] and not any(h.matches(name, cfg) for h in sweep.holdouts):
            members[name].append(i)
    for g, group in enumerate(sweep.groups):
        free = members[group.name]
        rng = np.random.default_rng(np.random.SeedSequence(sweep.seed, spawn_key=(2, g)))
        order = [free[i] for i in rng.permutation(len(free))]
        n_train = round(sweep.fractions["train"] * len(free))
        n_val = min(round(sweep.fractions["val"] * len(free)), len(free) - n_train)
        for rank, i in enumerate(order):
            out[i] = "train" if rank < n_train else "val" if rank < n_train + n_val else "test"
    return out
