"""Planning speed: seconds to plan a sweep of N runs, against validating one scenario.

The sweep is configs/population.toml (every random factor of its groups, a healthy
twin per faulty run) with its groups' realizations scaled to N runs in all and a
few machines (their draws and equilibria are the machines' cost, not the runs').
The baseline, measured in the same process, is one call of
:func:`datagen.config.load_config` with the overrides of a population run: the cost
of checking one scenario. The ratio says how many such checks planning spends a run;
on a machine shared with other work it moves less than the seconds do, and the CPU
seconds (``plan_cpu_s``) less than the wall-clock ones.

    NUMBA_CACHE_DIR=.numba_cache .venv/bin/python benchmarks/bench_plan.py \
        [--runs 100000] [--repeat 3] [--machines 8]
"""
from __future__ import annotations

import argparse
import json
import statistics
import time

from datagen import config_dir
from datagen.config import load_config, read_toml
from datagen.generation.sweep import load_sweep, plan
from datagen.physics.scenario import field_of


def population_tree(runs: int, machines: int) -> dict:
    """configs/population.toml with ``runs`` runs in all (its groups' shares kept)
    on ``machines`` machines, one held out for test and one for val."""
    tree = read_toml(config_dir() / "population.toml")
    groups = tree["sweep"]["group"]
    total = sum(g["realizations"] for g in groups)
    for g in groups:
        g["realizations"] = max(1, round(g["realizations"] * runs / total))
    groups[0]["realizations"] += runs - sum(g["realizations"] for g in groups)
    tree["machines"]["count"] = machines
    tree["split"].update(holdout_machines=1, val_machines=1)
    return tree


def baseline_s(overrides: dict, calls: int) -> float:
    """Seconds per :func:`load_config` of ``overrides`` (the best of three batches)."""
    best = float("inf")
    for _ in range(3):
        start = time.perf_counter()
        for _ in range(calls):
            load_config(None, overrides)
        best = min(best, (time.perf_counter() - start) / calls)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=100_000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--machines", type=int, default=8)
    parser.add_argument("--baseline-calls", type=int, default=500)
    args = parser.parse_args()
    sweep = load_sweep(population_tree(args.runs, args.machines))
    totals, cpu, runs = [], [], None
    for _ in range(args.repeat):
        start, start_cpu = time.perf_counter(), time.process_time()
        runs = plan(sweep).runs
        totals.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
    faulty = next(r for r in runs if r.group != "normal")
    overrides = {k: v for k, v in faulty.params.items() if field_of(k) is not None}
    per_check = baseline_s(overrides, args.baseline_calls)
    per_run = [t / len(runs) for t in totals]
    print(json.dumps({
        "runs": len(runs), "machines": args.machines,
        "plan_s": [round(t, 3) for t in totals],
        "plan_s_median": round(statistics.median(totals), 3),
        "plan_s_spread": round(max(totals) - min(totals), 3),
        "plan_cpu_s": [round(t, 3) for t in cpu],
        "per_run_us": round(statistics.median(per_run) * 1e6, 2),
        "baseline_load_config_us": round(per_check * 1e6, 2),
        "ratio_per_run_to_baseline": round(statistics.median(per_run) / per_check, 3)}))


if __name__ == "__main__":
    main()
