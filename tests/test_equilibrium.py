"""Static equilibrium (docs/model.md §8): Newton's method whose every step lowers the
potential, and, where it fails from the linearized guess, continuation from the plain
machine (no ball offsets, angles 0, no defect, no static load) to the run's state."""
import numpy as np
import pytest

from datagen.config import config_dir, load_config
from datagen.generation.sweep import load_sweep, plan
from datagen.physics import equilibrium
from datagen.physics.model import build_model
from datagen.physics.simulation import prepare


def residual(prep) -> float:
    """The largest force (N) left at a prepared run's initial state, over the weight."""
    q0 = prep.y0[:len(prep.y0) // 2]
    release = np.zeros((4, prep.model.ball_cos.shape[1]))
    release[prep.fault_bearing, prep.open_count > 0] = prep.windows.depth_m
    angles0 = np.array([a(0.0) for a in prep.kinematics.angles])
    force = equilibrium._static_force(prep.model, release, angles0)(q0)
    return float(np.abs(force).max() / np.abs(prep.model.gravity).sum())


def test_a_deep_defect_in_the_load_zone_has_an_equilibrium():
    # configs/randomized.toml, run 1631: a 1.6 x 1.0 mm outer-race defect in the load
    # zone of support_left, on a drawn machine; Newton's method from the guess, halving
    # its step until the residual fell, lost it.
    run = plan(load_sweep(config_dir() / "randomized.toml")).runs[1631]
    assert (run.group, run.scenario.fault.width_mm) == ("outer", 1.6)
    assert residual(prepare(run.scenario)) < 1e-8


# A run of the population (configs/population.toml, run 2357: a rolling-element
# defect of an intermediate bearing on machine m-d7fe32109c) whose generation stopped:
# from the linearized guess, Newton's method (halving its step until the residual fell),
# Levenberg-Marquardt and Powell's hybrid method found no equilibrium.
POPULATION_RUN_2357 = {
    "fault.type": "rolling_element", "fault.location": "intermediate_right",
    "fault.width_mm": 0.10038343322968572, "fault.depth_mm": 0.4218844376349193,
    "fault.phase_deg": 140.586664819958, "operating.cage_phase_deg": 342.072759078745,
    "loads.hp_unbalance_phase_deg": 251.48963999107326,
    "loads.lp_unbalance_phase_deg": 79.94717468875375, "slip.mean": 0.010922086429928446,
    "slip.std": 0.012224235533603219, "slip.correlation_revs": 0.6121732483371386,
    "slip.pocket_clearance_mm": 0.00769607328350681, "slip.seed": 5899615446466310446,
    "operating.hp_speed_hz": 9.250008187389824, "operating.speed_ratio": 1.3918435934137556,
    "bearings.support": "NICE-MFPT", "bearings.intermediate": "JIS6306",
    "bearings.support_size_scale": 0.7525477015612161,
    "bearings.intermediate_size_scale": 1.1815620652471293,
    "bearings.clearance_scale": 1.9971884124360146,
    "bearings.clearance_shift_um": 9.922707239494756,
    "bearings.stiffness_scale": 1.1392469612342786,
    "loads.hp_eccentricity_m": 1.9268651203933787e-05,
    "loads.lp_eccentricity_m": 5.796999177986031e-05,
    "loads.hp_static_load_n": 679.9736086074349,
}


@pytest.mark.parametrize("fault_type", ["rolling_element", "normal"])
def test_the_population_run_that_stopped_its_generation_has_an_equilibrium(fault_type):
    prep = prepare(load_config(None, {**POPULATION_RUN_2357, "fault.type": fault_type}))
    assert residual(prep) < 1e-8


def test_continuation_follows_the_equilibrium_from_the_plain_machine(monkeypatch):
    scenario = load_config(None, {**POPULATION_RUN_2357, "slip.pocket_clearance_mm": 0.2})
    prep = prepare(scenario)
    release = np.zeros((4, prep.model.ball_cos.shape[1]))
    angles0 = np.array([a(0.0) for a in prep.kinematics.angles])
    assert prep.model.static_load_n > 0 and np.abs(prep.model.ball_offsets_rad()).max() > 0
    states = []
    newton = equilibrium._newton

    def spy(model, release, angles0, q, tol_n, max_iter):
        if not states:                  # the direct try, from the guess, "fails"
            states.append(None)
            raise equilibrium.EquilibriumError("no static equilibrium: (test)")
        states.append((model.static_load_n, np.abs(model.ball_offsets_rad()).max(),
                       angles0.copy()))
        return newton(model, release, angles0, q, tol_n, max_iter)

    monkeypatch.setattr(equilibrium, "_newton", spy)
    q0 = equilibrium.static_equilibrium(prep.model, release, angles0)
    load0, offset0, turn0 = states[1]                     # the plain machine
    assert load0 == 0 and offset0 < 1e-12 and not turn0.any()
    assert states[-1][0] == pytest.approx(prep.model.static_load_n)
    force = equilibrium._static_force(prep.model, release, angles0)(q0)
    assert np.abs(force).max() < 1e-8 * np.abs(prep.model.gravity).sum()
    # The same state as Newton's method from the guess finds (the potential is convex).
    monkeypatch.setattr(equilibrium, "_newton", newton)
    direct = equilibrium.static_equilibrium(prep.model, release, angles0)
    np.testing.assert_allclose(q0, direct, rtol=0, atol=1e-12)


def test_a_lost_continuation_says_how_far_it_got(monkeypatch):
    model = build_model(load_config(None, POPULATION_RUN_2357))
    release = np.zeros((4, model.ball_cos.shape[1]))
    calls = []
    newton = equilibrium._newton

    def fails_past_half(model, release, angles0, q, tol_n, max_iter):
        calls.append(model.static_load_n)
        if len(calls) == 1 or model.static_load_n > 0.5 * POPULATION_RUN_2357[
                "loads.hp_static_load_n"]:
            raise equilibrium.EquilibriumError("no static equilibrium: (test)")
        return newton(model, release, angles0, q, tol_n, max_iter)

    monkeypatch.setattr(equilibrium, "_newton", fails_past_half)
    with pytest.raises(equilibrium.EquilibriumError, match=r"lost 0\.5 of the way"):
        equilibrium.static_equilibrium(model, release, np.zeros(6))
