"""The kernel against docs/model.md's equations, solve_ivp, and its own convergence."""
from dataclasses import replace
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from datagen.config import load_config
from datagen.physics.defects import active_at, open_at_start, window_events, wrap
from datagen.physics.faults import FAULT_KINDS
from datagen.physics.dynamics import accelerations
from datagen.physics.kinematics import steady_kinematics
from datagen.physics.model import BODY, N_DOF, build_model
from reference import plain_rk4_accelerations, solve_ivp_accelerations
from datagen.physics.simulation import SimulationDiverged, integrate_prepared, prepare, simulate


def eq2_force(x, y, cage_angle, z, cb, delta0, release):
    """docs/model.md §3 (the paper's Eq. (2)) written out ball by ball: the force on the
    outer ring (N)."""
    f = np.zeros(2)
    for j in range(z):
        theta = cage_angle + 2 * math.pi * j / z
        delta = x * math.cos(theta) + y * math.sin(theta) - delta0 - release[j]
        if delta > 0:
            f += cb * delta ** 1.5 * np.array([math.cos(theta), math.sin(theta)])
    return f


def test_bearing_forces_follow_eq2_and_restore():
    cfg = load_config(overrides={"loads.gravity_m_per_s2": 0.0, "operating.cage_phase_deg": 17.0})
    model = build_model(cfg)
    rng = np.random.default_rng(0)
    q = rng.normal(scale=8e-6, size=N_DOF)
    release = np.zeros((4, model.ball_cos.shape[1]))
    release[0, 3] = 1e-6
    phases = np.radians([17.0] * 4 + [0.0, 0.0])
    # Only the bearing forces: no springs, no dampers, no unbalance.
    model = replace(model, conn_coef=np.zeros_like(model.conn_coef))
    force = accelerations(model, q, np.zeros(N_DOF), phases, release) / model.inv_mass
    for b, (inner, outer) in enumerate(model.bear_idx):
        bearing = model.bearings[b]
        x = q[2 * inner] - q[2 * outer]
        y = q[2 * inner + 1] - q[2 * outer + 1]
        expected = eq2_force(x, y, phases[b], bearing.n_balls, bearing.contact_stiffness,
                             bearing.clearance_m, release[b])
        if b < 2:     # wR1 / wL1 carry only their support bearing: +F
            np.testing.assert_allclose(force[2 * outer:2 * outer + 2], expected, atol=1e-9)
        else:         # rR2 / rL2 carry only their intermediate bearing: -F
            np.testing.assert_allclose(force[2 * inner:2 * inner + 2], -expected, atol=1e-9)


def test_linear_connections_follow_the_model_md_table():
    """docs/model.md §1-2 written out by hand: the kernel's masses, springs and dampers,
    probed one unit displacement and velocity at a time with the bearings, gravity and
    unbalance taken out, give the stiffness and damping matrices exactly."""
    model = build_model(load_config())
    masses = dict(rp1=14.06, rR1=4.0, rL1=4.0, wR1=2.0, wL1=2.0, bR1=9.0, bL1=9.0,
                  rp2=20.22, rR2=2.0, rL2=2.0, c=50.0)
    mass = np.repeat([masses[b] for b in BODY], 2)
    np.testing.assert_allclose(1 / model.inv_mass, mass, rtol=1e-12)
    spec_k, spec_c = np.zeros((N_DOF, N_DOF)), np.zeros((N_DOF, N_DOF))

    def connect(matrix, a, b, value):      # b None: to the ground (absolute motion)
        for axis in (0, 1):
            i = 2 * BODY[a] + axis
            matrix[i, i] += value
            if b is not None:
                j = 2 * BODY[b] + axis
                matrix[j, j] += value
                matrix[i, j] -= value
                matrix[j, i] -= value

    for side in "RL":
        connect(spec_k, "rp1", f"r{side}1", 1.0e7)
        connect(spec_k, "rp2", f"r{side}2", 2.0e7)
        connect(spec_c, f"r{side}1", None, 1050.0)
        connect(spec_c, f"r{side}2", None, 1050.0)
        connect(spec_k, f"w{side}1", f"b{side}1", 2.5e7)
        connect(spec_c, f"w{side}1", f"b{side}1", 1050.0)
        connect(spec_k, f"b{side}1", "c", 2.5e7)
        connect(spec_c, f"b{side}1", "c", 2100.0)
    connect(spec_c, "rp1", None, 2100.0)
    connect(spec_c, "rp2", None, 2200.0)
    connect(spec_k, "c", None, 2.5e9)
    connect(spec_c, "c", None, 2100.0)

    no_contact = model.bear_coef.copy()
    no_contact[:, 0] = 0.0                         # no contact stiffness: no bearing force
    model = replace(model, gravity=np.zeros(N_DOF), bear_coef=no_contact)
    angles = np.zeros(6)
    code_k, code_c = np.zeros((N_DOF, N_DOF)), np.zeros((N_DOF, N_DOF))
    for j, unit in enumerate(np.eye(N_DOF)):
        code_k[:, j] = -accelerations(model, unit, np.zeros(N_DOF), angles) * mass
        code_c[:, j] = -accelerations(model, np.zeros(N_DOF), unit, angles) * mass
    np.testing.assert_allclose(code_k, spec_k, rtol=1e-12, atol=1e-6)
    np.testing.assert_allclose(code_c, spec_c, rtol=1e-12, atol=1e-9)


def test_contact_restores():
    cfg = load_config(overrides={"loads.gravity_m_per_s2": 0.0})
    model = build_model(cfg)
    q = np.zeros(N_DOF)
    q[2 * BODY["rR1"] + 1] = -20e-6          # push the right HP end down into its bearing
    model = replace(model, conn_coef=np.zeros_like(model.conn_coef))
    out = accelerations(model, q, np.zeros(N_DOF), np.zeros(6))
    assert out[2 * BODY["rR1"] + 1] > 0       # pushed back up
    assert out[2 * BODY["wR1"] + 1] < 0       # its outer ring pushed down


def test_rotor_ends_rest_on_their_bearings_under_gravity():
    cfg = load_config(overrides={"fault.type": "normal"})
    prep = prepare(cfg)
    q = prep.y0[:N_DOF]
    g = cfg.loads.gravity_m_per_s2
    m = cfg.masses
    weight_per_support = g * (m.hp_disc_kg + 2 * (m.hp_end_kg + m.intermediate_outer_ring_kg)
                              + m.lp_disc_kg + 2 * m.lp_end_kg) / 2
    bearing = prep.model.bearings[0]
    # The deflection that carries that weight on JIS6306 by Eq. (2): y < 0 (inner below outer).
    y_expected = brentq(lambda y: -eq2_force(0.0, y, 0.0, bearing.n_balls, bearing.contact_stiffness,
                                             bearing.clearance_m, np.zeros(8))[1] - weight_per_support,
                        -1e-4, -bearing.clearance_m)
    for side in "RL":
        y_rel = q[2 * BODY[f"r{side}1"] + 1] - q[2 * BODY[f"w{side}1"] + 1]
        assert y_rel < -bearing.clearance_m          # below the outer ring, past the clearance
        assert y_rel == pytest.approx(y_expected, rel=1e-4)
        assert y_rel > -bearing.clearance_m - 20e-6  # a Hertz deflection of microns, not through
    # The LP rotor hangs on the HP rotor through the intermediate bearings.
    inter = prep.model.bearings[2]
    assert q[2 * BODY["rR2"] + 1] - q[2 * BODY["rR1"] + 1] < -inter.clearance_m


def short_window(fault_type, steps_per_sample=1, **extra):
    overrides = {"fault.type": fault_type, "fault.phase_deg": -90.0,
                 "simulation.duration_s": 0.04, "simulation.settle_s": 0.0,
                 "simulation.steps_per_sample": steps_per_sample, **extra}
    return prepare(load_config(overrides=overrides))


def rel_l2(a, b):
    return np.linalg.norm(a - b) / np.linalg.norm(b)


@pytest.fixture(scope="module")
def dop853_inner():
    acc, _ = solve_ivp_accelerations(short_window("inner"), method="DOP853", rtol=1e-10, atol=1e-13)
    return acc


def test_agrees_with_solve_ivp_dop853(dop853_inner):
    acc, _ = integrate_prepared(short_window("inner"))
    for channel in range(acc.shape[1]):
        assert rel_l2(acc[:, channel], dop853_inner[:, channel]) < 5e-3


@pytest.mark.parametrize("fault_type, location, duration_s", [
    ("rolling_element", "support_right", 0.1), ("outer", "support_left", 0.04),
    ("inner", "intermediate_right", 0.1), ("outer", "intermediate_left", 0.1)])
def test_other_defects_and_bearings_agree_with_solve_ivp(fault_type, location, duration_s):
    """Each defect kind and both kinds of bearing against DOP853, on windows long enough
    that the defect changes every channel far more than the two integrators differ."""
    prep = short_window(fault_type, **{"fault.location": location, "fault.width_mm": 0.6,
                                       "fault.depth_mm": 1.0, "simulation.duration_s": duration_s})
    reference, _ = solve_ivp_accelerations(prep, method="DOP853", rtol=1e-10, atol=1e-13)
    acc, _ = integrate_prepared(prep)
    healthy, _ = integrate_prepared(short_window("normal", **{"simulation.duration_s": duration_s}))
    for channel in range(acc.shape[1]):
        error = rel_l2(acc[:, channel], reference[:, channel])
        assert error < 5e-3
        assert rel_l2(acc[:, channel], healthy[:, channel]) > 20 * error


def test_split_steps_keep_fourth_order_and_plain_steps_do_not(dop853_inner):
    ref = dop853_inner[:, 1]
    split = [rel_l2(integrate_prepared(short_window("inner", n))[0][:, 1], ref) for n in (1, 2, 4)]
    plain = [rel_l2(integrate_prepared(short_window("inner", n), split=False)[0][:, 1], ref)
             for n in (2, 8)]
    orders = np.log2(np.array(split[:-1]) / np.array(split[1:]))
    assert orders.min() > 3.5, orders
    plain_order = np.log2(plain[0] / plain[1]) / 2
    assert plain_order < 2.0, plain_order
    assert plain[1] > 10 * split[1]


@pytest.mark.parametrize("extra", [{}, {"slip.std": 0.05, "slip.seed": 5, "speed.profile": "ramp",
                                         "speed.ramp_end_factor": 1.5}])
def test_agrees_to_rounding_with_a_textbook_rk4_on_the_same_steps(extra):
    """The aligned reference (tests/reference.py): the same steps, split at the same
    defect events, with every angle's cosine and sine and each ball's taken afresh at
    every stage. What the kernel carries across stages and steps (rotated angles, the
    cage frame) changes the accelerations by rounding only."""
    prep = short_window("inner", **extra)
    acc, _ = integrate_prepared(prep)
    reference = plain_rk4_accelerations(prep)
    for channel in range(acc.shape[1]):
        assert rel_l2(acc[:, channel], reference[:, channel]) < 1e-9


VARYING = {
    "slip": {"slip.std": 0.05, "slip.mean": 0.02, "slip.pocket_clearance_mm": 0.2,
             "slip.seed": 4, "slip.correlation_revs": 0.1},
    "ramp": {"speed.profile": "ramp", "speed.ramp_end_factor": 2.0},
    "slip and ramp": {"slip.std": 0.05, "slip.seed": 5, "slip.correlation_revs": 0.1,
                      "speed.profile": "ramp", "speed.ramp_end_factor": 0.6},
}


@pytest.mark.parametrize("case", VARYING)
def test_fourth_order_holds_with_slip_and_a_speed_ramp(case):
    """The same test as above on a run whose cage angles are random (a fast slip
    fluctuation: its correlation time a tenth of a cage revolution) and whose speed
    ramps (30 to 60 Hz in 40 ms: the unbalance's angular-acceleration force is 13 % of
    its centrifugal one; or down to 18 Hz), against DOP853 on the same right-hand
    side. Each variation changes the signal far more than the integrators differ."""
    extra = VARYING[case]
    reference, _ = solve_ivp_accelerations(short_window("inner", **extra), method="DOP853",
                                           rtol=1e-10, atol=1e-13)
    ref = reference[:, 1]
    split = [rel_l2(integrate_prepared(short_window("inner", n, **extra))[0][:, 1], ref)
             for n in (1, 2, 4)]
    orders = np.log2(np.array(split[:-1]) / np.array(split[1:]))
    assert orders.min() > 3.5, orders
    plain = [rel_l2(integrate_prepared(short_window("inner", n, **extra), split=False)[0][:, 1],
                    ref) for n in (2, 8)]
    assert np.log2(plain[0] / plain[1]) / 2 < 2.0
    assert split[0] < 5e-3
    steady, _ = integrate_prepared(short_window("inner"))
    assert rel_l2(steady[:, 1], ref) > 20 * split[0]


def test_defect_events_from_a_random_cage_angle_match_it():
    """With slip the windows' angle is a piecewise cubic: each event is where it crosses
    a defect edge, found to machine precision (well inside a nanosecond)."""
    prep = short_window("inner", **{"simulation.duration_s": 0.5, **VARYING["slip"]})
    times, index, state = prep.events
    assert not prep.windows.track.is_linear and np.all(np.diff(times) >= 0)
    angle = prep.windows.track(times) + prep.windows.offset[index]
    edge = np.where(state == 1, 1.0, -1.0) * prep.windows.half_width[index] * np.sign(
        prep.windows.track(0.5) - prep.windows.track(0.0))
    assert np.max(np.abs(wrap(angle + edge))) < 1e-12
    for t, w, s in zip(times[:40], index[:40], state[:40]):
        assert (active_at(prep.windows, t - 1e-9)[w], active_at(prep.windows, t + 1e-9)[w]) \
            == (not s, bool(s))


def test_defect_events_match_the_kinematics():
    prep = short_window("inner", **{"simulation.duration_s": 0.2})
    times, index, state = prep.events
    assert len(times) > 0 and np.all(np.diff(times) >= 0)
    for t, w, s in zip(times[:40], index[:40], state[:40]):
        before = active_at(prep.windows, t - 1e-9)[w]
        after = active_at(prep.windows, t + 1e-9)[w]
        assert (before, after) == (not s, bool(s))
    # Each ball meets the defect once per relative revolution: BPFI / Z per ball.
    bpfi = simulate(load_config(overrides={"simulation.duration_s": 0.01}))\
        .metadata["bpfi_hz"]
    entries = np.sum(state == 1)
    assert entries == pytest.approx(bpfi * 0.2, abs=prep.windows.ball.size)


def test_a_defect_on_a_window_edge_at_t0_opens_before_it_closes():
    """Phases within rounding of an edge: replaying the events from the state at t = 0
    never closes a window that is not open (it would cancel that ball's defect)."""
    cfg = load_config()
    model = build_model(cfg)
    bearing, motion = model.bearings[0], steady_kinematics(cfg, model, 0.2).motions[0]
    half = math.asin(0.3e-3 / bearing.inner_race_m)
    for phase in [half + k * 1e-17 for k in range(-3, 4)] + [-half, math.nextafter(half, 0)]:
        windows = FAULT_KINDS["inner"].windows(bearing, motion, 0.0, phase, 0.3e-3, 2.5e-3)
        events = window_events(windows, 0.2)
        is_open = open_at_start(windows, events).astype(int)
        for w, s in zip(events[1], events[2]):
            is_open[w] += 1 if s else -1
            assert is_open[w] in (0, 1), phase


def test_release_depth_against_hand_computed_values():
    """docs/model.md §4 for the JIS6306 (ball 11.9 mm, D_i 40.1 mm, D_o 63.9 mm): at 0.3 mm
    wide, C_dr = 1.8911 um, C_di = 0.5611 um, C_do = 0.3521 um; at 1.6 mm, C_dr =
    54.027 um and C_do = 10.017 um (r - sqrt(r^2 - (L_D/2)^2) worked by hand)."""
    depth = {name: kind.release_depth for name, kind in FAULT_KINDS.items()}
    from datagen.physics.bearings import Bearing
    b = Bearing("JIS6306", 63.9e-3, 40.1e-3, 8, 13.34e9, 5e-6)
    um = 1e-6
    assert depth["inner"](b, 0.3e-3, 2.5e-3) == pytest.approx(2.4522 * um, rel=1e-4)
    assert depth["inner"](b, 0.3e-3, 0.1 * um) == pytest.approx(0.6611 * um, rel=1e-4)
    assert depth["outer"](b, 0.3e-3, 2.5e-3) == pytest.approx(1.5390 * um, rel=1e-4)
    assert depth["rolling_element"](b, 0.3e-3, 2.5e-3) == pytest.approx(1.8911 * um, rel=1e-4)
    assert depth["outer"](b, 1.6e-3, 20 * um) == pytest.approx(9.983 * um, rel=1e-3)
    assert depth["outer"](b, 1.6e-3, 5 * um) == 0.0   # shallower than the race's sag


def test_divergence_is_reported():
    # A 1 ms step is far beyond RK4's stability limit for the kHz contact modes.
    cfg = load_config(overrides={"simulation.duration_s": 0.5, "simulation.settle_s": 0.0,
                                 "simulation.fs_hz": 1000.0})
    with pytest.raises(SimulationDiverged, match="diverged at t = "):
        simulate(cfg)


def test_recorded_displacement_is_consistent_with_the_acceleration():
    """Every channel is the acceleration of its own body and direction (docs/model.md §7)."""
    channels = {"acc_bR1_x": "bR1", "acc_bR1_y": "bR1", "acc_bL1_x": "bL1", "acc_bL1_y": "bL1",
                "acc_c_x": "c", "acc_c_y": "c"}
    velocities = [f"v{name[-1]}_{body}" for name, body in channels.items()]
    result = simulate(load_config(overrides={"simulation.duration_s": 0.05, "simulation.settle_s": 0.05,
                                             "simulation.fs_hz": 102400.0}),
                      states=("y_bR1", *velocities))
    fs = result.metadata["fs"]
    y, vy = result.states["y_bR1"], result.states["vy_bR1"]
    np.testing.assert_allclose(np.gradient(y, 1 / fs)[2:-2], vy[2:-2], rtol=0, atol=2e-3 * np.abs(vy).max())
    assert sorted(result.channels) == sorted(channels)
    for name, velocity in zip(channels, velocities):
        acc, v = result.channels[name], result.states[velocity]
        np.testing.assert_allclose(np.gradient(v, 1 / fs)[2:-2], acc[2:-2], rtol=0,
                                   atol=2e-2 * np.abs(acc).max(), err_msg=name)
    with pytest.raises(Exception, match="state 'z_rp1'"):
        simulate(load_config(overrides={"simulation.duration_s": 0.01}), states=("z_rp1",))
