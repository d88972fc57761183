"""Speed and accuracy of the simulator on the paper case (docs/model.md §9), one core.

Prints simulated seconds per wall second, the relative L2 error of the right
seat's vertical acceleration against a converged reference, and the same for
scipy's solve_ivp (RK45, rtol 1e-6) and for a plain fixed-step RK4 that steps
over the defect's jumps, as ratios against the project's integrator measured
in the same run; the integrator against the aligned reference (a textbook RK4 on
the same steps and defect events that evaluates every angle afresh at each stage,
tests/reference.py), timed alternately, as the integrator's speed over the
reference's; and the integrator on the same case with slipping balls and a speed
ramp (docs/model.md §10.1-10.2), timed alternately with the steady one.

    NUMBA_NUM_THREADS=1 .venv/bin/python benchmarks/bench_simulate.py [--duration 4]
"""
from __future__ import annotations

import argparse
import os
from pathlib import Path
import sys
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
# The independent integrator, the tests' oracle.
sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

import numpy as np  # noqa: E402

from datagen.config import load_config  # noqa: E402
from datagen.physics.simulation import integrate_prepared, prepare, simulate  # noqa: E402
from reference import plain_rk4_accelerations, solve_ivp_accelerations  # noqa: E402

CHANNEL = 1     # acc_bR1_y
# Slip of measured bearings (1 % mean, 2 % fluctuation, a pocket play) and a run-up
# from 30 to 36 Hz over the record.
VARYING = {"slip.mean": 0.01, "slip.std": 0.02, "slip.pocket_clearance_mm": 0.1, "slip.seed": 1,
           "speed.profile": "ramp", "speed.ramp_end_factor": 1.2}


def rel_l2(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def best_of(fn, repeats: int) -> float:
    """The least CPU time (s) of this process over ``repeats`` calls: one core's work,
    the wall time on a quiet machine, and not inflated by other work on the cores."""
    best = np.inf
    for _ in range(repeats):
        start = time.process_time()
        fn()
        best = min(best, time.process_time() - start)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=4.0, help="recorded seconds per timed run")
    parser.add_argument("--error-window", type=float, default=0.5,
                        help="seconds compared against the converged reference")
    parser.add_argument("--scipy-window", type=float, default=0.05,
                        help="seconds run through solve_ivp RK45")
    parser.add_argument("--aligned-window", type=float, default=1.0,
                        help="recorded seconds timed against the aligned reference")
    parser.add_argument("--repeats", type=int, default=7,
                        help="alternate timings of the steady and the slipping, ramping case")
    args = parser.parse_args()

    def cfg(duration, settle=0.2, **extra):
        return load_config(overrides={"simulation.duration_s": duration,
                                      "simulation.settle_s": settle, **extra})

    simulate(cfg(0.01))     # compile (or load the cache) outside the timings
    wall = best_of(lambda: simulate(cfg(args.duration)), 3)
    simulated = args.duration + 0.2
    rate = simulated / wall

    # Slip and a ramp against the steady case, alternately: the whole simulation (the
    # kinematics, the defect events, the tachometer) and the integrator alone.
    steady_cfg, varying_cfg = cfg(args.duration), cfg(args.duration, **VARYING)
    steady_prep, varying_prep = prepare(steady_cfg), prepare(varying_cfg)
    simulate(varying_cfg)
    steady_wall = varying_wall = steady_sim = varying_sim = np.inf
    for _ in range(args.repeats):
        steady_sim = min(steady_sim, best_of(lambda: simulate(steady_cfg), 1))
        varying_sim = min(varying_sim, best_of(lambda: simulate(varying_cfg), 1))
        steady_wall = min(steady_wall, best_of(lambda: integrate_prepared(steady_prep), 1))
        varying_wall = min(varying_wall, best_of(lambda: integrate_prepared(varying_prep), 1))
    varying_err = rel_l2(integrate_prepared(prepare(cfg(args.error_window, **VARYING)))[0][:, CHANNEL],
                         integrate_prepared(prepare(cfg(args.error_window, **{
                             **VARYING, "simulation.steps_per_sample": 16})))[0][:, CHANNEL])

    # Accuracy: one step per sample against 16 steps per sample (converged: the
    # integrator keeps fourth order, so its error there is ~1e-8).
    window = cfg(args.error_window)
    ours = integrate_prepared(prepare(window))[0][:, CHANNEL]
    converged = integrate_prepared(prepare(cfg(args.error_window, **{
        "simulation.steps_per_sample": 16})))[0][:, CHANNEL]
    err = rel_l2(ours, converged)

    # A plain fixed-step RK4 at 5 us (8 steps per 25.6 kHz sample) over the jumps.
    plain_prep = prepare(cfg(args.error_window, **{"simulation.steps_per_sample": 8}))
    plain_wall = best_of(lambda: integrate_prepared(plain_prep, split=False), 2)
    plain_err = rel_l2(integrate_prepared(plain_prep, split=False)[0][:, CHANNEL], converged)
    plain_rate = (args.error_window + 0.2) / plain_wall

    # The aligned reference: the same steps and events, everything evaluated afresh.
    aligned_prep = prepare(cfg(args.aligned_window))
    ours_wall = aligned_wall = np.inf
    for _ in range(args.repeats):
        ours_wall = min(ours_wall, best_of(lambda: integrate_prepared(aligned_prep), 1))
        aligned_wall = min(aligned_wall, best_of(lambda: plain_rk4_accelerations(aligned_prep), 1))
    aligned_err = rel_l2(integrate_prepared(aligned_prep)[0][:, CHANNEL],
                         plain_rk4_accelerations(aligned_prep)[:, CHANNEL])
    aligned_simulated = args.aligned_window + 0.2

    # scipy's solve_ivp RK45 on the same compiled right-hand side, from rest.
    short = prepare(cfg(args.scipy_window, settle=0.0))
    start = time.process_time()
    rk45, nfev = solve_ivp_accelerations(short, method="RK45", rtol=1e-6, atol=1e-12)
    scipy_wall = time.process_time() - start
    short_ours = integrate_prepared(short)[0][:, CHANNEL]
    short_ref = integrate_prepared(prepare(cfg(args.scipy_window, settle=0.0, **{
        "simulation.steps_per_sample": 16})))[0][:, CHANNEL]
    scipy_rate = args.scipy_window / scipy_wall
    dop853 = solve_ivp_accelerations(short, method="DOP853", rtol=1e-10, atol=1e-13)[0][:, CHANNEL]

    print("paper case (inner race, 0.3 mm x 2.5 mm, f_r = 30 Hz), fs = 25.6 kHz, one core")
    print(f"{'integrator':44s} {'sim s / wall s':>14s} {'ratio':>7s} {'rel. L2 error':>14s}")
    print(f"{'RK4, steps split at defect edges, 1/sample':44s} {rate:14.1f} {1.0:7.2f} {err:14.2e}")
    print(f"{'RK4, fixed 4.9 us step over the jumps':44s} {plain_rate:14.2f} "
          f"{plain_rate / rate:7.3f} {plain_err:14.2e}")
    print(f"{'solve_ivp RK45 rtol 1e-6 (' + str(nfev) + ' evaluations)':44s} {scipy_rate:14.3f} "
          f"{scipy_rate / rate:7.4f} {rel_l2(rk45[:, CHANNEL], short_ref):14.2e}")
    print(f"integrator alone against the aligned reference, best of {args.repeats} alternate "
          f"runs of {aligned_simulated:.1f} s:")
    print(f"{'RK4, steps split at defect edges, 1/sample':44s} "
          f"{aligned_simulated / ours_wall:14.1f} {1.0:7.2f}")
    print(f"{'aligned reference (textbook RK4, same steps)':44s} "
          f"{aligned_simulated / aligned_wall:14.2f} {ours_wall / aligned_wall:7.3f} "
          f"{aligned_err:14.2e}")
    print(f"speed against the aligned reference: {aligned_wall / ours_wall:.2f} (goal >= 2)")
    print(f"timed run: {simulated:.1f} s simulated (settle included) in {wall:.3f} s")
    print(f"error windows: {args.error_window} s after 0.2 s settle against RK4 x16; "
          f"solve_ivp {args.scipy_window} s from rest against RK4 x16")
    print(f"cross-check, same {args.scipy_window} s window: RK4 1/sample vs DOP853 rtol 1e-10: "
          f"{rel_l2(short_ours, dop853):.2e}; RK4 x16 vs DOP853: {rel_l2(short_ref, dop853):.2e}")
    print()
    print("with slip (mean 1 %, fluctuation 2 %, pocket play 0.1 mm) and a 30-36 Hz ramp, "
          f"best of {args.repeats} alternate runs of {simulated:.1f} s:")
    print(f"{'steady (today), simulate()':44s} {simulated / steady_sim:14.1f} {1.0:7.2f}")
    print(f"{'slip and ramp, simulate()':44s} {simulated / varying_sim:14.1f} "
          f"{steady_sim / varying_sim:7.2f}")
    print(f"{'steady (today), integrator alone':44s} {simulated / steady_wall:14.1f} {1.0:7.2f}")
    print(f"{'slip and ramp, integrator alone':44s} {simulated / varying_wall:14.1f} "
          f"{steady_wall / varying_wall:7.2f} {varying_err:14.2e}")
    print(f"speed with slip and a ramp / today's: {steady_sim / varying_sim:.2f} whole simulation, "
          f"{steady_wall / varying_wall:.2f} integrator (goal >= 0.80)")


if __name__ == "__main__":
    main()
