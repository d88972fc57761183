"""A sweep config in, the deterministic list of runs out.

A sweep TOML (see configs/quick.toml, configs/default.toml) has::

    seed = 7                      # sweep seed (the CLI's --seed replaces it)
    name = "quick"                # optional label
    [base]                        # scenario overrides on top of the paper config
    simulation.duration_s = 0.5   #   (nested tables or dotted keys)
    [sweep]
    realizations = 2              # random draws per grid point (a group may override)
    [sweep.grid]                  # every group: a list is levels, a scalar is fixed
    "operating.speed_ratio" = [1.3, 1.5]
    [sweep.random]                # every group, drawn per run:
    "fault.phase_deg" = { uniform = [0.0, 360.0] }   # or loguniform = [a, b], choice = [...],
    #   normal = [mean, sd, low, high] (truncated), integer = [a, b] (a seed);
    #   factor = true: times the base value
    on_failure = "redraw"         # a run without equilibrium, or diverging: drawn again
    max_redraws = 20              #   from derived seeds (redrawn), or "fail": checked at planning
    [[sweep.group]]               # conditional groups, each its own grid / random factors
    name = "inner"
    grid = { "fault.type" = "inner", "fault.width_mm" = [0.1, 0.3] }
    [noise]
    clean = true                  # keep the noise-free record
    kinds = ["white", "pink"]
    snr_db = [10.0, 0.0]          # one record per (kind, level), plus the clean one
    [split]
    train = 0.7                   # fractions of the runs of each group (not held out)
    val = 0.15
    test = 0.15
    [[split.holdout]]             # runs matching go to test: above, below, equals or in
    key = "operating.hp_speed_hz"
    above = 50.0
    holdout_machines = 2          # (with [machines]) every run of 2 machines goes to test
    val_machines = 1              # and every run of 1 other machine to val (the fractions
                                  # then cut the remaining machines' runs)
    [machines]                    # randomized machines (datagen.generation.machines)
    count = 8                     # machines; each run is dealt one
    on_failure = "redraw"         # a draw without equilibrium or stable step: redraw | fail
    max_redraws = 20
    [machines.random]             # drawn once per machine, the syntax of sweep.random
    "masses.hp_disc_kg" = { uniform = [0.8, 1.2], factor = true }
    [output]
    max_shard_mb = 64.0           # bound on a shard's raw signal bytes, as read
    channels = ["acc_bR1_y"]      # the channels stored (default all six)
    fault_contribution = true     # runs.parquet: how much each fault adds to its clean
                                  # record, against the same run without the defect
    layout = "stored_noise"       # or "noise_at_read": each run's clean record stored
                                  # once, the noisy ones drawn again by the reader
                                  # (the same samples; needs noise.clean = true)

Runs are ordered by group, then grid point (the last key varies fastest), then
realization. Run i draws its random factors from ``SeedSequence(seed,
spawn_key=(0, i))`` and the noise of its k-th noise level from ``spawn_key=(1, i,
k)``; a run whose ``[slip]``, ``[measurement]`` or ``[interference]`` differs from the
defaults gets that table's ``seed`` from ``spawn_key=(3, i, j)`` (unless the sweep
sets it), so nothing depends on how the runs are later scheduled. Every run's
scenario is checked once, when it is planned, before anything runs.
runs.parquet records every swept and drawn value and the derived seeds (a column per
config key, named by it: the dotted columns are a run's scenario), the machine of
each run (``machine_index``, ``machine_id``, ``machine_redraws``) and, where a run has
a measurement chain, what each channel drew (``chain_CHANNEL_resonance1_hz``, ...).

The config is read and checked by :mod:`.sweep_config`, planned into runs, each
carrying its :class:`~datagen.physics.scenario.Scenario`, by :mod:`.planning` and
sized by :mod:`.sizing`; this module gathers what they offer.

Examples
--------
>>> from datagen import config_dir
>>> from datagen.generation.sweep import load_sweep, plan
>>> sweep = load_sweep(config_dir() / "quick.toml")
>>> runs = plan(sweep).runs
>>> sweep.seed, len(runs), [level.label for level in sweep.noise]
(7, 32, ['clean', 'white+0dB', 'pink+0dB'])
>>> runs[0].scenario.fault.type == runs[0].params["fault.type"]
True
"""
from __future__ import annotations

from .planning import (CHAIN_PREFIX, DISTRACTOR_COLUMN, MACHINE_COLUMNS, Plan, Run,
                       assign_splits, plan, plan_runs, redrawn)
from .sizing import BYTES_PER_SAMPLE, MAX_RUNS, SweepSize, check_size, runs_per_shard, sweep_size
from .sweep_config import (HOLDOUT_OPS, RANDOM_KINDS, RUN_SEEDS, Group, Holdout, NoiseLevel,
                           RandomFactor, Sweep, load_sweep)

__all__ = ["BYTES_PER_SAMPLE", "CHAIN_PREFIX", "DISTRACTOR_COLUMN", "HOLDOUT_OPS",
           "MACHINE_COLUMNS", "MAX_RUNS", "RANDOM_KINDS", "RUN_SEEDS", "Group", "Holdout",
           "NoiseLevel", "Plan", "RandomFactor", "Run", "Sweep", "SweepSize", "assign_splits",
           "check_size", "load_sweep", "plan", "plan_runs", "redrawn", "runs_per_shard",
           "sweep_size"]
