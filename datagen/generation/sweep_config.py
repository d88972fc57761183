"""A sweep config read and checked into a :class:`Sweep`: its keys, the values of its
grids and the ends of its random factors, each against the scenario's declared keys
and rules (the format: :mod:`datagen.generation.sweep`). What the sweep's runs are is
:mod:`.planning`'s; how large it is, :mod:`.sizing`'s.
"""
from __future__ import annotations

from dataclasses import dataclass
import functools
import math
from pathlib import Path
from typing import Any

import numpy as np
from scipy.special import ndtr, ndtri

from ..config import ConfigError, load_config, read_toml
from ..dataset import LAYOUTS, NOISE_AT_READ, SPLITS, STORED_NOISE
from .machines import FAILURE_POLICIES, MachineSpec
from ..physics.scenario import SCHEMA, Scenario, field_at, field_of
from ..physics.faults import HEALTHY
from ..physics.model import CHANNELS
from ..validation import SNR_DB, Field, as_table, check_keys, check_value
from ..physics.noise import NOISE_KINDS

HOLDOUT_OPS = ("above", "below", "equals", "in")
_TOP_KEYS = ("seed", "name", "base", "sweep", "noise", "split", "machines", "output")
# The per-run seeds a sweep derives, one spawn index each.
RUN_SEEDS = tuple(f"{section}.{key}" for section, fields in SCHEMA.items()
                  for key, field in fields.items() if field.run_seed)


@dataclass(frozen=True)
class NoiseLevel:
    """One record per run: kind ``none`` (clean, snr_db +inf), ``white`` or ``pink``."""

    kind: str
    snr_db: float

    @property
    def label(self) -> str:
        return "clean" if self.kind == "none" else f"{self.kind}{self.snr_db:+g}dB"


@dataclass(frozen=True)
class RandomFactor:
    """A factor drawn per run (or per machine): uniform or log-uniform on [low, high],
    a normal [mean, sd] truncated to [low, high], a choice, or an integer uniform in
    [low, high] (a seed); with a ``nominal`` (``factor = true``), the number drawn
    multiplies it."""

    kind: str
    values: tuple
    nominal: float | None = None

    def draw(self, rng: np.random.Generator) -> Any:
        if self.kind == "choice":
            value = self.values[int(rng.integers(len(self.values)))]
        elif self.kind == "integer":
            value = int(rng.integers(self.values[0], self.values[1] + 1))
        elif self.kind == "normal":
            mean, sd, low, high = self.values
            value = float(min(max(mean + sd * ndtri(rng.uniform(*self._quantiles)), low), high))
        elif self.kind == "loguniform":
            low, high = self.values
            value = float(math.exp(rng.uniform(math.log(low), math.log(high))))
        else:
            value = float(rng.uniform(*self.values))
        return value if self.nominal is None else value * self.nominal

    @functools.cached_property
    def _quantiles(self) -> tuple[float, float]:
        """A normal's bounds as quantiles of its untruncated law."""
        mean, sd, low, high = self.values
        return ndtr((low - mean) / sd), ndtr((high - mean) / sd)

    def extremes(self) -> list:
        """The values a draw can reach at its ends (every one, for a choice)."""
        ends = self.values if self.kind == "choice" else self.values[-2:]
        return list(ends) if self.nominal is None else [v * self.nominal for v in ends]


@dataclass(frozen=True)
class Group:
    """A conditional block of the sweep: its own grid and random factors."""

    name: str
    realizations: int
    grid: dict[str, list]
    random: dict[str, RandomFactor]


@dataclass(frozen=True)
class Holdout:
    """Runs whose scenario value at ``key`` satisfies ``op value`` go to test."""

    key: str
    op: str
    value: Any
    groups: tuple[str, ...] | None

    def matches(self, group: str, scenario: Scenario) -> bool:
        if self.groups is not None and group not in self.groups:
            return False
        got = scenario.get(self.key)
        if self.op == "above":
            return got > self.value
        if self.op == "below":
            return got < self.value
        options = self.value if self.op == "in" else [self.value]
        return any(_same(got, option) for option in options)


@dataclass(frozen=True)
class Sweep:
    """A validated sweep config; ``tree`` is the TOML as given, seed filled in."""

    seed: int
    base: dict[str, Any]
    groups: tuple[Group, ...]
    noise: tuple[NoiseLevel, ...]
    fractions: dict[str, float]
    holdouts: tuple[Holdout, ...]
    max_shard_mb: float
    tree: dict
    machines: MachineSpec | None = None
    holdout_machines: int = 0
    val_machines: int = 0
    layout: str = STORED_NOISE
    channels: tuple[str, ...] = tuple(CHANNELS)
    fault_contribution: bool = False
    runs_on_failure: str = "redraw"
    runs_max_redraws: int = 20

    @property
    def stored_records_per_run(self) -> int:
        """How many records of a run hold their signals on disk."""
        return 1 if self.layout == NOISE_AT_READ else len(self.noise)


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, (int, float)) and not isinstance(b, bool):
        return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)
    return a == b


def _is_random_spec(value: Any) -> bool:
    return (isinstance(value, dict) and sum(k in RANDOM_KINDS for k in value) == 1
            and all(k in RANDOM_KINDS or k == "factor" for k in value))


def _flatten(table: dict, prefix: str = "", leaf=lambda name, value: False) -> dict:
    """Nested tables to dotted keys; a non-table or ``leaf(name, value)`` stops the descent."""
    out = {}
    for key, value in table.items():
        name = f"{prefix}{key}"
        if not isinstance(value, dict) or leaf(name, value):
            out[name] = value
        else:
            out.update(_flatten(value, name + ".", leaf))
    return out


def _partial(overrides: dict) -> Scenario:
    """The scenario of overrides that only part of a run's (the base, one level of a
    factor): every key and rule checked but the fault's, which holds for a whole run
    (its type, width and depth may come from different factors), so checked for each."""
    if "fault.type" in overrides:
        check_value("fault.type", overrides["fault.type"], SCHEMA["fault"]["type"])
    return load_config(None, {**overrides, "fault.type": HEALTHY})


def _check_scenario_value(where: str, key: str, value: Any, base: dict) -> None:
    """Validate one value of ``key`` on top of the sweep's base overrides."""
    try:
        _partial({**base, key: value})
    except ConfigError as err:
        raise ConfigError(f"{where}: {err}") from None


def _grid(where: str, table: Any, base: dict) -> dict[str, list]:
    out = {}
    for key, value in _flatten(as_table(where, table)).items():
        field_at(key, where)
        levels = value if isinstance(value, list) else [value]
        if not levels:
            raise ConfigError(f"{where}.{key} = []: expected a value or a non-empty list")
        for level in levels:
            _check_scenario_value(f"{where}.{key}", key, level, base)
        out[key] = levels
    return out


def _random(where: str, table: Any, base: dict) -> dict[str, RandomFactor]:
    def leaf(name: str, value: dict) -> bool:
        return _is_random_spec(value) or field_of(name) is not None

    nominal_cfg = _partial(base)
    out = {}
    for key, spec in _flatten(as_table(where, table), leaf=leaf).items():
        field = field_at(key, where)
        if not _is_random_spec(spec):
            raise ConfigError(f"{where}.{key} = {spec!r}: expected a table with one of "
                              + ", ".join(RANDOM_KINDS) + " (and factor = true or false)")
        kind = next(k for k in spec if k in RANDOM_KINDS)
        here = f"{where}.{key}.{kind}"
        values = check_value(here, spec[kind], RANDOM_FIELDS[kind])
        factor = check_value(f"{where}.{key}.factor", spec.get("factor", False), FLAG)
        nominal = None
        if factor:
            nominal = nominal_cfg.get(key)
            if field.kind is not float:
                raise ConfigError(f"{where}.{key}.factor: {key} is not a number to scale")
        drawn = RandomFactor(kind, tuple(values), nominal)
        for value in drawn.extremes():
            _check_scenario_value(here, key, value, base)
        out[key] = drawn
    return out


def _integer_bounds(here: str, values: Any) -> list[int]:
    """[low, high] of an integer factor."""
    if not (isinstance(values, list) and len(values) == 2
            and all(isinstance(v, int) and not isinstance(v, bool) for v in values)
            and values[0] <= values[1]):
        raise ValueError(f"{here} = {values!r}: expected [low, high], integers, low <= high")
    return list(values)


def _numbers(values: Any, count: int) -> bool:
    return (isinstance(values, list) and len(values) == count
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                    for v in values))


def _range_bounds(here: str, values: Any, positive: bool = False) -> list[float]:
    """[low, high] of a uniform (or, ``positive``, a log-uniform) factor."""
    if not (_numbers(values, 2) and values[0] <= values[1]) or (positive and values[0] <= 0):
        raise ValueError(f"{here} = {values!r}: expected [low, high] of finite numbers with "
                         "low <= high" + (" and low > 0" if positive else ""))
    return [float(v) for v in values]


def _normal_bounds(here: str, values: Any) -> list[float]:
    """[mean, sd, low, high] of a truncated normal factor, its mean within its bounds
    (one far outside puts every draw on a bound)."""
    if not (_numbers(values, 4) and values[1] > 0 and values[2] < values[3]):
        raise ValueError(f"{here} = {values!r}: expected [mean, sd, low, high] of finite "
                         "numbers with sd > 0 and low < high")
    mean, sd, low, high = values
    if not low <= mean <= high:
        side, bound = ("above high", high) if mean > high else ("below low", low)
        raise ValueError(f"{here} = {values!r}: the mean lies {abs(mean - bound) / sd:.3g} "
                         f"sd {side}, so the draws pile up at {bound:g}; expected "
                         "low <= mean <= high")
    return [float(v) for v in values]


def _choices(here: str, values: Any) -> list:
    if not isinstance(values, list) or not values:
        raise ValueError(f"{here} = {values!r}: expected a non-empty list")
    return values


# What each kind of random factor takes.
RANDOM_FIELDS = {
    "uniform": Field(check=_range_bounds),
    "loguniform": Field(check=lambda here, values: _range_bounds(here, values, positive=True)),
    "normal": Field(check=_normal_bounds), "integer": Field(check=_integer_bounds),
    "choice": Field(check=_choices)}
RANDOM_KINDS = tuple(RANDOM_FIELDS)
COUNT, NONNEGATIVE = Field(int, 1), Field(int, 0)
FLAG = Field(bool)


def _groups(sweep: dict, base: dict) -> tuple[Group, ...]:
    check_keys("sweep", sweep, ("realizations", "grid", "random", "group", "on_failure",
                                 "max_redraws"))
    realizations = check_value("sweep.realizations", sweep.get("realizations", 1), COUNT)
    grid = _grid("sweep.grid", sweep.get("grid", {}), base)
    random = _random("sweep.random", sweep.get("random", {}), base)
    _disjoint("sweep", grid, random)
    specs = sweep.get("group", [{"name": "all"}])
    if not isinstance(specs, list) or not specs:
        raise ConfigError(f"sweep.group = {specs!r}: expected one or more [[sweep.group]] tables")
    groups = []
    for i, spec in enumerate(specs):
        spec = as_table(f"sweep.group[{i}]", spec)
        name = spec.get("name")
        if not isinstance(name, str) or not name:
            raise ConfigError(f"sweep.group[{i}].name = {name!r}: expected a non-empty string")
        where = f"sweep.group[{name}]"
        check_keys(where, spec, ("name", "realizations", "grid", "random"))
        if any(g.name == name for g in groups):
            raise ConfigError(f"{where}: two groups are named {name!r}")
        own_grid = _grid(f"{where}.grid", spec.get("grid", {}), base)
        own_random = _random(f"{where}.random", spec.get("random", {}), base)
        _disjoint(where, own_grid, own_random)
        groups.append(Group(
            name=name,
            realizations=check_value(f"{where}.realizations",
                                     spec.get("realizations", realizations), COUNT),
            grid={**{k: v for k, v in grid.items() if k not in own_random}, **own_grid},
            random={**{k: v for k, v in random.items() if k not in own_grid}, **own_random}))
        _check_extremes(f"{where}.random", groups[-1].random, groups[-1].grid, base)
    return tuple(groups)


def _check_extremes(where: str, random: dict[str, RandomFactor], grid: dict[str, list],
                    base: dict) -> None:
    """The ends of every random factor with every level of the grid it is drawn with
    (a ramp factor that reaches 0 Hz with the grid's speed.profile = "ramp")."""
    for key, factor in random.items():
        for value in factor.extremes():
            for level_key, levels in grid.items():
                for level in levels:
                    _check_scenario_value(f"{where}.{key} with {level_key} = {level!r}", key,
                                          value, {**base, level_key: level})


def _disjoint(where: str, grid: dict, random: dict) -> None:
    both = [k for k in grid if k in random]
    if both:
        raise ConfigError(f"{where}: {both[0]} is both a grid and a random factor")


def _noise(noise: Any) -> tuple[NoiseLevel, ...]:
    noise = as_table("noise", noise)
    check_keys("noise", noise, ("clean", "kinds", "snr_db"))
    clean = check_value("noise.clean", noise.get("clean", True), FLAG)
    kinds = noise.get("kinds", ["white"])
    if not isinstance(kinds, list) or any(k not in NOISE_KINDS for k in kinds) \
            or len(set(kinds)) != len(kinds):
        raise ConfigError(f"noise.kinds = {kinds!r}: expected a list of distinct "
                          + ", ".join(NOISE_KINDS))
    levels = noise.get("snr_db", [])
    if not isinstance(levels, list):
        raise ConfigError(f"noise.snr_db = {levels!r}: expected a list of numbers")
    snrs = [check_value("noise.snr_db", v, Field(float, *SNR_DB)) for v in levels]
    if len(set(snrs)) != len(snrs):
        raise ConfigError(f"noise.snr_db = {levels!r}: expected distinct levels")
    out = ([NoiseLevel("none", math.inf)] if clean else []) + [
        NoiseLevel(kind, snr) for kind in kinds for snr in snrs]
    if not out:
        raise ConfigError("noise: no record per run (set clean = true or give kinds and snr_db)")
    return tuple(out)


def _split(split: Any, group_names: list[str], base: dict,
           machines: MachineSpec | None) -> tuple[dict[str, float], tuple[Holdout, ...], int]:
    split = as_table("split", split)
    check_keys("split", split, (*SPLITS, "holdout", "holdout_machines", "val_machines"))
    n_held = check_value("split.holdout_machines", split.get("holdout_machines", 0),
                         NONNEGATIVE)
    n_val = check_value("split.val_machines", split.get("val_machines", 0), NONNEGATIVE)
    if (n_held or n_val) and (machines is None or n_held + n_val >= machines.count):
        raise ConfigError(f"split.holdout_machines + split.val_machines = {n_held + n_val}: "
                          "expected fewer than machines.count "
                          f"({machines.count if machines else 'no [machines]'})")
    defaults = {"train": 0.7, "val": 0.15, "test": 0.15}
    fractions = {s: check_value(f"split.{s}", split.get(s, defaults[s]), Field(float, 0.0, 1.0))
                 for s in SPLITS}
    if not math.isclose(sum(fractions.values()), 1.0, abs_tol=1e-9):
        raise ConfigError("split: train + val + test = "
                          f"{sum(fractions.values()):g}: expected 1")
    holdouts = []
    specs = split.get("holdout", [])
    if not isinstance(specs, list):
        raise ConfigError(f"split.holdout = {specs!r}: expected [[split.holdout]] tables")
    for i, spec in enumerate(specs):
        where = f"split.holdout[{i}]"
        spec = as_table(where, spec)
        check_keys(where, spec, ("key", "groups", *HOLDOUT_OPS))
        key = spec.get("key")
        if not isinstance(key, str):
            raise ConfigError(f"{where}.key = {key!r}: expected a scenario key such as "
                              "'operating.hp_speed_hz'")
        field = field_at(key, f"{where}.key")
        ops = [op for op in HOLDOUT_OPS if op in spec]
        if len(ops) != 1:
            raise ConfigError(f"{where}: expected exactly one of " + ", ".join(HOLDOUT_OPS))
        op, value = ops[0], spec[ops[0]]
        if op in ("above", "below"):
            if field.kind not in (int, float):
                raise ConfigError(f"{where}.{op}: {key} is not a number; use equals or in")
            value = check_value(f"{where}.{op}", value, Field(float))
        else:
            if op == "in" and not isinstance(value, list):
                raise ConfigError(f"{where}.in = {value!r}: expected a list")
            for v in value if op == "in" else [value]:
                _check_scenario_value(f"{where}.{op}", key, v, base)
        groups = spec.get("groups")
        if groups is not None and (not isinstance(groups, list)
                                   or any(g not in group_names for g in groups)):
            raise ConfigError(f"{where}.groups = {groups!r}: expected a list of group names: "
                              + ", ".join(group_names))
        holdouts.append(Holdout(key, op, value, None if groups is None else tuple(groups)))
    return fractions, tuple(holdouts), n_held, n_val


def _machines(table: Any, base: dict, groups: tuple[Group, ...]) -> MachineSpec | None:
    """The ``[machines]`` table: how many machines, what they draw, what a bad draw does."""
    if table is None:
        return None
    table = as_table("machines", table)
    check_keys("machines", table, ("count", "on_failure", "max_redraws", "random"))
    on_failure, max_redraws = _failure_policy("machines", table)
    random = _random("machines.random", table.get("random", {}), base)
    if not random:
        raise ConfigError("machines.random: expected at least one parameter to draw per machine")
    for group in groups:
        both = [k for k in random if k in group.grid or k in group.random]
        if both:
            raise ConfigError(f"machines.random: {both[0]} is also swept in "
                              f"sweep.group[{group.name}]")
        _check_extremes(f"machines.random (sweep.group[{group.name}])", random, group.grid, base)
    count = check_value("machines.count", table.get("count", 1), COUNT)
    runs = sum(g.realizations * math.prod(len(v) for v in g.grid.values()) for g in groups)
    if count > runs:
        raise ConfigError(f"machines.count = {count}: more than the sweep's {runs} runs (each "
                          "machine is drawn for runs of its own)")
    return MachineSpec(count=count, random=random, on_failure=on_failure,
                       max_redraws=max_redraws)


def _failure_policy(where: str, table: dict) -> tuple[str, int]:
    """``on_failure`` (redraw or fail) and ``max_redraws`` of a [machines] or [sweep]
    table."""
    on_failure = check_value(f"{where}.on_failure", table.get("on_failure", "redraw"),
                             Field(str, choices=FAILURE_POLICIES))
    return on_failure, check_value(f"{where}.max_redraws", table.get("max_redraws", 20),
                                   NONNEGATIVE)


def load_sweep(source: str | Path | dict, seed: int | None = None,
               layout: str | None = None) -> Sweep:
    """Read and validate a sweep config: its keys, and every scenario it makes.

    Parameters
    ----------
    source : str, Path or dict
        A sweep TOML file, or one already parsed (the format: this module's docstring,
        docs/generate.md).
    seed : int, optional
        Replaces the config's ``seed``.
    layout : {"stored_noise", "noise_at_read"}, optional
        Replaces its ``output.layout``.

    Returns
    -------
    Sweep
        The validated sweep; :func:`plan` lists its runs.

    Raises
    ------
    ConfigError
        In one line that names the bad key (and the file).

    Examples
    --------
    >>> from datagen import config_dir
    >>> from datagen.generation.sweep import load_sweep, plan
    >>> sweep = load_sweep(config_dir() / "quick.toml")
    >>> sweep.seed, len(plan(sweep).runs), [level.label for level in sweep.noise]
    (7, 32, ['clean', 'white+0dB', 'pink+0dB'])
    """
    if isinstance(source, dict):
        return _parse(source, seed, layout)
    try:
        return _parse(read_toml(source), seed, layout)
    except ConfigError as err:
        message = str(err)
        prefix = f"{Path(source).name}: "
        raise ConfigError(message if str(source) in message else prefix + message) from None


def _parse(tree: dict, seed: int | None, layout: str | None) -> Sweep:
    check_keys("sweep config", tree, _TOP_KEYS)
    tree = dict(tree)
    if seed is not None:
        tree["seed"] = seed
    if layout is not None:
        tree["output"] = {**as_table("output", tree.get("output", {})), "layout": layout}
    seed = tree.setdefault("seed", 0)
    check_value("seed", seed, NONNEGATIVE)
    check_value("name", tree.get("name", ""), Field(str))
    base = _flatten(as_table("base", tree.get("base", {})))
    for key in base:
        field_at(key, "base")
    try:
        _partial(base)
    except ConfigError as err:
        raise ConfigError(f"base: {err}") from None
    sweep_table = as_table("sweep", tree.get("sweep", {}))
    groups = _groups(sweep_table, base)
    runs_on_failure, runs_max_redraws = _failure_policy("sweep", sweep_table)
    noise = _noise(tree.get("noise", {}))
    machines = _machines(tree.get("machines"), base, groups)
    fractions, holdouts, n_held, n_val = _split(tree.get("split", {}), [g.name for g in groups], base,
                                         machines)
    output = as_table("output", tree.get("output", {}))
    check_keys("output", output, ("max_shard_mb", "layout", "channels", "fault_contribution"))
    max_shard_mb = check_value("output.max_shard_mb", output.get("max_shard_mb", 64.0),
                               Field(float, 1e-3, 1e5))
    layout = _layout(output.get("layout", STORED_NOISE), noise)
    channels = output.get("channels", list(CHANNELS))
    if (not isinstance(channels, list) or not channels or len(set(channels)) != len(channels)
            or any(c not in CHANNELS for c in channels)):
        raise ConfigError(f"output.channels = {channels!r}: expected distinct names among "
                          + ", ".join(CHANNELS))
    contribution = check_value("output.fault_contribution",
                               output.get("fault_contribution", False), FLAG)
    return Sweep(seed=seed, base=base, groups=groups, noise=noise, fractions=fractions,
                 holdouts=holdouts, max_shard_mb=max_shard_mb, tree=tree, machines=machines,
                 holdout_machines=n_held, val_machines=n_val, layout=layout,
                 channels=tuple(c for c in CHANNELS if c in channels),
                 fault_contribution=contribution, runs_on_failure=runs_on_failure,
                 runs_max_redraws=runs_max_redraws)


def _layout(layout: Any, noise: tuple[NoiseLevel, ...]) -> str:
    """output.layout, checked: noise_at_read draws the noisy records from the clean one."""
    layout = check_value("output.layout", layout, Field(str, choices=LAYOUTS))
    if layout == NOISE_AT_READ and all(level.kind != "none" for level in noise):
        raise ConfigError("output.layout = 'noise_at_read' stores each run's clean record and "
                          "draws the noisy ones from it: it needs noise.clean = true")
    return layout


