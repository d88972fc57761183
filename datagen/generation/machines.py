"""Randomized machines of a sweep (docs/model.md §10.3).

A machine is one draw of model parameters (masses, stiffnesses, damping, contact
stiffness, clearance, unbalance, ...: the ``[machines.random]`` table of a sweep),
shared by several runs. Draw ``a`` of machine ``m`` comes from SeedSequence(seed,
spawn_key=(4, m, a)). A draw is kept when the machine has a static equilibrium and
its linearization about it is stable under RK4 at STABILITY_MARGIN times the largest
integrator step of its runs; otherwise it is redrawn (counted) or, with
``on_failure = "fail"``, the sweep fails in one line naming the machine and why.
Runs are dealt to machines group by group, each machine getting as many runs of a
group as the others (give or take one), in an order shuffled by spawn key (5, g); a
group with fewer runs than machines is shared among the splits' machines, so that
every split sees every group (:func:`deal`). A split can hold machines out whole:
their runs all go to test, or to val.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
import hashlib
import json
from typing import TYPE_CHECKING, Any

import numpy as np

from ..config import ConfigError, load_config
from ..physics.equilibrium import EquilibriumError, linear_modes, static_equilibrium
from ..physics.faults import HEALTHY
from ..physics.kinematics import build_kinematics
from ..physics.model import build_model
from ..physics.scenario import Scenario
from ..physics.simulation import prepare

if TYPE_CHECKING:
    from .sweep_config import RandomFactor

FAILURE_POLICIES = ("redraw", "fail")
STABILITY_MARGIN = 1.5
AMPLIFICATION_TOLERANCE = 1e-9


@dataclass(frozen=True)
class MachineSpec:
    """count machines drawn from ``random`` (dotted key -> factor); on_failure:
    redraw or fail; max_redraws: how many rejected draws a machine may take."""

    count: int
    random: dict[str, "RandomFactor"]
    on_failure: str
    max_redraws: int


@dataclass(frozen=True)
class Machine:
    """A kept draw: its index, its id (``m-`` and 10 hex digits of the SHA-256 of its
    values), the drawn values (dotted key -> value), how many draws it rejected and why."""

    index: int
    machine_id: str
    values: dict[str, Any]
    redraws: int
    rejected: tuple[str, ...]


def rk4_amplification(z: np.ndarray) -> np.ndarray:
    """|R(z)| of the classical RK4 step for h lambda = z."""
    return np.abs(1 + z + z ** 2 / 2 + z ** 3 / 6 + z ** 4 / 24)


def rejection(scenario: Scenario, step_s: float) -> str | None:
    """Why a healthy machine of this validated config cannot be run at an integrator
    step of step_s seconds (no static equilibrium; a mode RK4 would amplify), or None."""
    model = build_model(scenario)
    kinematics = build_kinematics(scenario, model, 0, 1)
    angles0 = np.array([a(0.0) for a in kinematics.angles])
    release = np.zeros((4, model.ball_cos.shape[1]))
    try:
        q0 = static_equilibrium(model, release, angles0)
    except EquilibriumError as err:
        return str(err)
    modes = linear_modes(model, q0, release, angles0)
    worst = modes[np.argmax(rk4_amplification(STABILITY_MARGIN * step_s * modes))]
    # A mode of (numerically) zero frequency grows too slowly to matter: a rotor that
    # hangs on one ball may drift sideways, within its clearance.
    if rk4_amplification(STABILITY_MARGIN * step_s * worst) > 1.0 + AMPLIFICATION_TOLERANCE:
        return (f"a mode at {abs(worst) / (2 * np.pi):.4g} Hz is unstable under RK4 at "
                f"{STABILITY_MARGIN:g} x the {step_s * 1e6:.3g} us step; raise "
                "simulation.steps_per_sample or narrow the ranges")
    return None


def run_rejection(scenario: Scenario, twin: bool = False) -> str | None:
    """Why a run of this validated config cannot start (no static equilibrium; with
    ``twin``, none for its healthy twin either), or None."""
    scenarios = [scenario]
    if twin and scenario.fault.type != HEALTHY:
        scenarios.append(scenario.replace(fault=dataclasses.replace(scenario.fault,
                                                                    type=HEALTHY)))
    for each in scenarios:
        try:
            prepare(each)
        except EquilibriumError as err:
            return str(err) + (" (its healthy twin)" if each is not scenario else "")
    return None


def machine_id(values: dict[str, Any]) -> str:
    return "m-" + hashlib.sha256(json.dumps(values, sort_keys=True).encode()).hexdigest()[:10]


def draw_machine(spec: MachineSpec, seed: int, index: int, base: dict,
                 step_s: float) -> Machine:
    """Machine ``index``: draws until one is kept (ConfigError when the policy or the
    budget of redraws says to stop)."""
    rejected = []
    for attempt in range(spec.max_redraws + 1):
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(4, index, attempt)))
        values = {key: factor.draw(rng) for key, factor in spec.random.items()}
        try:
            why = rejection(load_config(None, {**base, **values, "fault.type": "normal"}), step_s)
        except ConfigError as err:
            why = str(err)
        if why is None:
            return Machine(index, machine_id(values), values, attempt, tuple(rejected))
        rejected.append(why)
        if spec.on_failure == "fail":
            raise ConfigError(f"machines: machine {index} (draw {attempt}): {why}; drawn "
                              + ", ".join(f"{k} = {v:.6g}" for k, v in values.items()
                                          if isinstance(v, float))
                              + "; set machines.on_failure = 'redraw' to draw it again")
    raise ConfigError(f"machines: machine {index}: {len(rejected)} draws rejected, the last "
                      f"because {rejected[-1]}; narrow machines.random or raise "
                      "machines.max_redraws")


def deal(group_sizes: list[int], count: int, seed: int,
         machine_split: list[str | None] | None = None,
         group_names: list[str] | None = None) -> list[int]:
    """The machine of every run (runs in group order). A group with at least as many
    runs as machines gives every machine as many as the others, give or take one, in
    an order shuffled by SeedSequence(seed, spawn_key=(5, group)). A smaller group is
    shared among the splits' machines (``machine_split``: each machine's split, test or
    val for those held out, None for the others) in proportion to their numbers, at
    least one run for each, each run on the machine of that split that has the fewest
    runs so far (ties in a seeded order), so that every split sees every group;
    ConfigError naming the group when it has fewer runs than splits."""
    splits = machine_split or [None] * count
    parts = {name: [m for m in range(count) if splits[m] == name]
             for name in dict.fromkeys(splits)}
    load = np.zeros(count, dtype=np.int64)
    out = []
    for g, size in enumerate(group_sizes):
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(5, g)))
        if size >= count:
            chosen = [int(m) for m in rng.permutation(np.resize(np.arange(count), size))]
        else:
            if size < len(parts):
                name = group_names[g] if group_names else str(g)
                raise ConfigError(
                    f"sweep.group[{name}]: {size} run(s) cannot reach the machines of every "
                    f"split ({len(parts)}: " + ", ".join(
                        f"{'train' if s is None else s} {len(ms)}" for s, ms in parts.items())
                    + f"); give it at least {len(parts)} runs, or one per machine")
            chosen = []
            for members, share in zip(parts.values(), _shares(size, [len(ms) for ms in
                                                                     parts.values()])):
                order = rng.permutation(members)
                picked = order[np.argsort(load[order], kind="stable")][:share]
                chosen += [int(m) for m in picked]
            chosen = [chosen[i] for i in rng.permutation(len(chosen))]
        np.add.at(load, chosen, 1)
        out += chosen
    return out


def _shares(total: int, sizes: list[int]) -> list[int]:
    """total split in proportion to sizes (largest remainder), at least one each."""
    exact = np.asarray(sizes, dtype=float) * (total - len(sizes)) / sum(sizes)
    shares = np.floor(exact).astype(int) + 1
    remainder = total - shares.sum()
    shares[np.argsort(-(exact - np.floor(exact)), kind="stable")[:remainder]] += 1
    return [int(s) for s in shares]


def held_out(count: int, n_held: int, seed: int, n_val: int = 0) -> tuple[set[int], set[int]]:
    """The machines (indices) whose runs all go to test (n_held of count) and those
    whose runs all go to val (the next n_val of the same seeded order, so that adding
    validation machines leaves the test machines as they were)."""
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(6,)))
    order = [int(m) for m in rng.permutation(count)]
    return set(order[:n_held]), set(order[n_held:n_held + n_val])


def summary(machines: list[Machine], held: set[int], validating: set[int] = frozenset()) -> dict:
    """The manifest's account of a sweep's machines: their ids, which are held out for
    test and for validation, the draws rejected (with their reasons)."""
    return {"count": len(machines), "held_out": sorted(machines[m].machine_id for m in held),
            "validation": sorted(machines[m].machine_id for m in validating),
            "redraws": sum(m.redraws for m in machines),
            "rejected": {m.machine_id: list(m.rejected) for m in machines if m.rejected}}
