"""Numba kernels: the right-hand side of the 22-DOF model and its RK4 integrator.

Private functions on flat arrays (shapes in the docstrings, SI units), called through
:func:`accelerations` here, which checks its inputs, and
:func:`datagen.physics.simulation.integrate_prepared`, which builds the integrator's
from a prepared scenario. ``MODEL`` below is the tuple of arrays returned by
:meth:`datagen.physics.model.Model.kernel_args`.

The six turning angles (four cages, two unbalances) advance by rotations of their
cosines and sines. In a steady run every rate is constant and each step turns them
by fixed rotations. Otherwise (a speed profile, a fluctuating slip) each angle is a
cubic in time on every piece between knots that lie on step boundaries
(:meth:`datagen.physics.kinematics.Kinematics.kernel_tracks`); a step turns it by the cubic's
increments, and the unbalance forces follow the speed and the angular acceleration
of each disc (docs/model.md §10.2).

The bodies each spring-damper and each bearing joins are compile-time constants
(:data:`datagen.physics.model.CONN_IDX`, :data:`~datagen.physics.model.BEAR_IDX`):
the loops over them unroll with their indices folded in, a fifth of the kernel's
time. The force arithmetic is the same, operation by operation, as with the indices
read from arrays.
"""
from __future__ import annotations

import math
import numpy as np
from numba import njit

from .model import BEAR_IDX, CONN_IDX, Model

N_DOF = 22
N_ANGLES = 6          # four cage angles, then the HP and LP unbalance angles
STATUS_OK, STATUS_NONFINITE, STATUS_RUNAWAY = 0, 1, 2


def accelerations(model: Model, q: np.ndarray, v: np.ndarray, angles_rad: np.ndarray,
                  release: np.ndarray | None = None,
                  unbalance: np.ndarray | None = None) -> np.ndarray:
    """The 22 accelerations (m/s^2) of the model at one instant.

    Parameters
    ----------
    model : Model
        The kernel arrays of a scenario (:func:`datagen.physics.model.build_model`).
    q, v : ndarray, shape (22,)
        Displacements (m) and velocities (m/s), x and y of each body.
    angles_rad : ndarray, shape (6,)
        The four cage angles and the HP and LP unbalance angles (rad).
    release : ndarray, shape (4, z_max), optional
        A defect's clearance release per bearing and ball (m); default none.
    unbalance : ndarray, shape (2, 2), optional
        Each disc's m e omega^2 and m e alpha (N); default none (a static state).

    Returns
    -------
    ndarray, shape (22,)
    """
    z_max = model.ball_cos.shape[1]
    arrays = {"q": (q, (N_DOF,)), "v": (v, (N_DOF,)), "angles_rad": (angles_rad, (N_ANGLES,)),
              "release": (np.zeros((4, z_max)) if release is None else release, (4, z_max)),
              "unbalance": (np.zeros((2, 2)) if unbalance is None else unbalance, (2, 2))}
    checked = {}
    for name, (value, shape) in arrays.items():
        value = np.asarray(value, dtype=np.float64)
        if value.shape != shape:
            raise ValueError(f"{name}: expected shape {shape}, got {value.shape}")
        checked[name] = value
    out = np.zeros(N_DOF)
    angles = checked["angles_rad"]
    _accelerations(checked["q"], checked["v"], np.cos(angles), np.sin(angles),
                   checked["release"], checked["unbalance"], out, False, *model.kernel_args())
    return out


@njit(cache=True, fastmath=True, inline="always")
def _accelerations(q, v, cos_a, sin_a, release, unbalance, out, loaded_only, inv_mass, gravity,
                   conn_coef, unbalance_dof, bear_coef, ball_cos, ball_sin):
    """Write the 22 accelerations (m/s^2) for displacements q and velocities v (22,).

    cos_a, sin_a (6,): cosine and sine of the cage and unbalance angles at this
    time; release (4, z_max): the defect's clearance release per ball (m);
    unbalance (2, 2): for each disc m e omega^2 and m e alpha (N), the force
    m e (omega^2 cos phi + alpha sin phi, omega^2 sin phi - alpha cos phi);
    loaded_only: skip the balls out of contact, as the integrator does (inlined
    there, where fastmath does not hold and the loop stays scalar); False, every
    ball slot branch-free, which vectorizes where this function is compiled on its
    own with fastmath (:func:`accelerations`) and keeps the sums it always had;
    the remaining arrays are ``MODEL``.
    """
    for i in range(N_DOF):
        out[i] = gravity[i]
    for n in range(CONN_IDX.shape[0]):
        a = CONN_IDX[n, 0]
        b = CONN_IDX[n, 1]
        for ax in range(2):
            ia = 2 * a + ax
            if b < N_DOF // 2:
                ib = 2 * b + ax
                f = conn_coef[n, ax] * (q[ia] - q[ib]) + conn_coef[n, 2 + ax] * (v[ia] - v[ib])
                out[ib] += f
            else:
                f = conn_coef[n, ax] * q[ia] + conn_coef[n, 2 + ax] * v[ia]
            out[ia] -= f
    for r in range(2):
        ix = unbalance_dof[r]
        out[ix] += unbalance[r, 0] * cos_a[4 + r]
        out[ix + 1] += unbalance[r, 0] * sin_a[4 + r]
        out[ix] += unbalance[r, 1] * sin_a[4 + r]
        out[ix + 1] -= unbalance[r, 1] * cos_a[4 + r]
    n_ball = ball_cos.shape[1]
    for br in range(4):
        ii = 2 * BEAR_IDX[br, 0]
        io = 2 * BEAR_IDX[br, 1]
        x = q[ii] - q[io]
        y = q[ii + 1] - q[io + 1]
        c = cos_a[br]
        s = sin_a[br]
        # Relative displacement in the cage frame: ball j sits at angle 2 pi j / Z there.
        xc = x * c + y * s
        yc = y * c - x * s
        fx = 0.0
        fy = 0.0
        d0 = bear_coef[br, 1]
        bc = ball_cos[br]
        bs = ball_sin[br]
        rel = release[br]
        # Padding balls (cos = sin = 0) add nothing. loaded_only: a square root only
        # for the balls in contact (a ball out of it adds an exact zero).
        for j in range(n_ball):
            delta = xc * bc[j] + yc * bs[j] - d0 - rel[j]
            if loaded_only and delta <= 0.0:
                continue
            delta = max(delta, 0.0)
            f = delta * math.sqrt(delta)
            fx += f * bc[j]
            fy += f * bs[j]
        cb = bear_coef[br, 0]
        fx_frame = cb * (fx * c - fy * s)
        fy_frame = cb * (fx * s + fy * c)
        out[ii] -= fx_frame
        out[ii + 1] -= fy_frame
        out[io] += fx_frame
        out[io + 1] += fy_frame
    for i in range(N_DOF):
        out[i] *= inv_mass[i]


@njit(cache=True, inline="always")
def _rhs(y, dy, cos_a, sin_a, release, unbalance, inv_mass, gravity, conn_coef, unbalance_dof,
         bear_coef, ball_cos, ball_sin):
    n = N_DOF
    for i in range(n):
        dy[i] = y[n + i]
    _accelerations(y[:n], y[n:], cos_a, sin_a, release, unbalance, dy[n:], True, inv_mass,
                   gravity, conn_coef, unbalance_dof, bear_coef, ball_cos, ball_sin)


@njit(cache=True, inline="always")
def _rotate(cos_a, sin_a, rot_c, rot_s, out_c, out_s):
    for k in range(N_ANGLES):
        c = cos_a[k] * rot_c[k] - sin_a[k] * rot_s[k]
        s = sin_a[k] * rot_c[k] + cos_a[k] * rot_s[k]
        out_c[k] = c
        out_s[k] = s


@njit(cache=True, inline="always")
def _cubic(c, u):
    """c[0] + c[1] u + c[2] u^2 + c[3] u^3."""
    return c[0] + u * (c[1] + u * (c[2] + u * c[3]))


# Taylor coefficients of cos and sin, to d^8 and d^9: below SMALL_ANGLE they are exact
# to rounding (the next terms are below 3e-20).
_C2, _C4, _C6, _C8 = 1 / 2, 1 / 24, 1 / 720, 1 / 40320
_S3, _S5, _S7, _S9 = 1 / 6, 1 / 120, 1 / 5040, 1 / 362880
SMALL_ANGLE = 0.05


@njit(cache=True, inline="always")
def _half_step_turns(coef, u0, dt, small, rc, rs, rc2, rs2):
    """cos and sin of each angle's increment over the two half steps of [u0, u0 + dt]
    on its piece: coef (4, 6), the cubics' coefficients by power (the constant term
    cancels). ``small``: every increment is below SMALL_ANGLE (Taylor series)."""
    uh = u0 + 0.5 * dt
    u1 = u0 + dt
    for k in range(N_ANGLES):
        p1 = coef[1, k]
        p2 = coef[2, k]
        p3 = coef[3, k]
        a0 = u0 * (p1 + u0 * (p2 + u0 * p3))
        ah = uh * (p1 + uh * (p2 + uh * p3))
        a1 = u1 * (p1 + u1 * (p2 + u1 * p3))
        d = ah - a0
        e = a1 - ah
        if small:
            d2 = d * d
            e2 = e * e
            rc[k] = 1.0 - d2 * (_C2 - d2 * (_C4 - d2 * (_C6 - d2 * _C8)))
            rs[k] = d * (1.0 - d2 * (_S3 - d2 * (_S5 - d2 * (_S7 - d2 * _S9))))
            rc2[k] = 1.0 - e2 * (_C2 - e2 * (_C4 - e2 * (_C6 - e2 * _C8)))
            rs2[k] = e * (1.0 - e2 * (_S3 - e2 * (_S5 - e2 * (_S7 - e2 * _S9))))
        else:
            rc[k] = math.cos(d)
            rs[k] = math.sin(d)
            rc2[k] = math.cos(e)
            rs2[k] = math.sin(e)


@njit(cache=True, inline="always")
def _unbalance_at(speed, u, kg_m, out):
    """out (2, 2): m e omega^2 and m e alpha of each disc, its speed omega0 + alpha u."""
    for r in range(2):
        omega = speed[r, 0] + speed[r, 1] * u
        out[r, 0] = kg_m[r] * omega * omega
        out[r, 1] = kg_m[r] * speed[r, 1]


@njit(cache=True, inline="always")
def _apply_events(t, ei, ev_t, ev_w, ev_state, win_ball, depth, count, release_row):
    """Apply every event with time <= t from index ei; return the next index."""
    n_ev = ev_t.shape[0]
    while ei < n_ev and ev_t[ei] <= t:
        ball = win_ball[ev_w[ei]]
        count[ball] += 1 if ev_state[ei] == 1 else -1
        release_row[ball] = depth if count[ball] > 0 else 0.0
        ei += 1
    return ei


@njit(cache=True)
def _integrate(y, h, n_steps, steps_per_sample, first_record_step, n_samples,
              angle_rate, angle_phase, unbalance, tracks, ev_t, ev_w, ev_state, win_ball,
              fault_bearing, depth, count, split, acc_dofs, state_idx, max_disp, model):
    """Fixed-step RK4 from t = 0 over ``n_steps`` steps of ``h`` seconds.

    y (44,): the initial state [q, v], advanced in place. A steady run turns the
    angles at angle_rate (6,) rad/s from angle_phase (6,) rad, with unbalance
    (2, 2) the discs' forces (:func:`_accelerations`). Otherwise ``tracks`` =
    (knot_step (m + 1,), knot_s (m + 1,), angle_coef (m, 4, 6), speed_coef (m, 2, 2),
    unbalance_kg_m (2,), small) gives the angles and the discs' speeds piece by piece
    (:meth:`datagen.physics.kinematics.Kinematics.kernel_tracks`; small: no angle turns by
    SMALL_ANGLE or more in half a step); a steady run passes knot_step of length 0. Steps are split at the
    defect windows' event times (ev_t, ev_w, ev_state, sorted) when ``split``;
    otherwise the defect state is taken at each stage's time, as a plain
    fixed-step integrator would. count (z_max,): open windows per ball at t = 0.
    Every ``steps_per_sample`` steps from ``first_record_step`` on, the
    accelerations at acc_dofs and the states at state_idx are recorded.

    Returns (acc (n_samples, len(acc_dofs)), states (n_samples, len(state_idx)),
    status, time of failure): status 1 for a non-finite state, 2 for a bearing
    displacement beyond ``max_disp`` (m).
    """
    inv_mass, gravity, conn_coef, unbalance_dof, bear_coef, ball_cos, ball_sin = model
    knot_step, knot_s, angle_coef, speed_coef, kg_m, small = tracks
    varying = knot_step.shape[0] > 0
    n = N_DOF
    n_state = 2 * n
    acc = np.zeros((n_samples, acc_dofs.shape[0]))
    states = np.zeros((n_samples, state_idx.shape[0]))
    k1 = np.zeros(n_state)
    k2 = np.zeros(n_state)
    k3 = np.zeros(n_state)
    k4 = np.zeros(n_state)
    tmp = np.zeros(n_state)
    release = np.zeros((4, ball_cos.shape[1]))
    for b in range(count.shape[0]):
        if count[b] > 0:
            release[fault_bearing, b] = depth
    c0 = np.zeros(N_ANGLES)
    s0 = np.zeros(N_ANGLES)
    ch = np.zeros(N_ANGLES)
    sh = np.zeros(N_ANGLES)
    c1 = np.zeros(N_ANGLES)
    s1 = np.zeros(N_ANGLES)
    rc_full = np.zeros(N_ANGLES)
    rs_full = np.zeros(N_ANGLES)
    rc = np.zeros(N_ANGLES)
    rs = np.zeros(N_ANGLES)
    # A steady run turns both half steps alike (rc2 is rc); a varying one by each
    # half step's own increment.
    rc2 = np.zeros(N_ANGLES) if varying else rc
    rs2 = np.zeros(N_ANGLES) if varying else rs
    ub0 = unbalance.copy()
    ubh = unbalance.copy()
    ub1 = unbalance.copy()
    for k in range(N_ANGLES):
        rc_full[k] = math.cos(angle_rate[k] * h / 2)
        rs_full[k] = math.sin(angle_rate[k] * h / 2)
    seg = 0
    ei = 0
    t = 0.0
    for step in range(n_steps):
        t_end = (step + 1) * h
        if varying:
            while knot_step[seg + 1] <= step:
                seg += 1
            if step % 256 == 0:
                for k in range(N_ANGLES):
                    angle = _cubic(angle_coef[seg, :, k], t - knot_s[seg])
                    c0[k] = math.cos(angle)
                    s0[k] = math.sin(angle)
        elif step % 256 == 0:
            for k in range(N_ANGLES):
                c0[k] = math.cos(angle_rate[k] * t + angle_phase[k])
                s0[k] = math.sin(angle_rate[k] * t + angle_phase[k])
        record = step >= first_record_step and (step - first_record_step) % steps_per_sample == 0
        first = True
        while True:
            t_stop = t_end
            if split and ei < ev_t.shape[0] and ev_t[ei] < t_end:
                t_stop = ev_t[ei]
            dt = t_stop - t
            if dt > 0.0:
                if varying:
                    u0 = t - knot_s[seg]
                    _half_step_turns(angle_coef[seg], u0, dt, small, rc, rs, rc2, rs2)
                    uh = u0 + 0.5 * dt
                    u1 = u0 + dt
                    _unbalance_at(speed_coef[seg], u0, kg_m, ub0)
                    _unbalance_at(speed_coef[seg], uh, kg_m, ubh)
                    _unbalance_at(speed_coef[seg], u1, kg_m, ub1)
                elif first and t_stop == t_end:
                    for k in range(N_ANGLES):
                        rc[k] = rc_full[k]
                        rs[k] = rs_full[k]
                else:
                    for k in range(N_ANGLES):
                        rc[k] = math.cos(angle_rate[k] * dt / 2)
                        rs[k] = math.sin(angle_rate[k] * dt / 2)
                _rotate(c0, s0, rc, rs, ch, sh)
                _rotate(ch, sh, rc2, rs2, c1, s1)
                if not split:
                    ei = _apply_events(t, ei, ev_t, ev_w, ev_state, win_ball, depth,
                                       count, release[fault_bearing])
                _rhs(y, k1, c0, s0, release, ub0,
                     inv_mass, gravity, conn_coef, unbalance_dof, bear_coef, ball_cos, ball_sin)
                if first and record:
                    row = (step - first_record_step) // steps_per_sample
                    for i in range(acc_dofs.shape[0]):
                        acc[row, i] = k1[n + acc_dofs[i]]
                    for i in range(state_idx.shape[0]):
                        states[row, i] = y[state_idx[i]]
                first = False
                for i in range(n_state):
                    tmp[i] = y[i] + 0.5 * dt * k1[i]
                if not split:
                    ei = _apply_events(t + 0.5 * dt, ei, ev_t, ev_w, ev_state, win_ball, depth,
                                       count, release[fault_bearing])
                _rhs(tmp, k2, ch, sh, release, ubh,
                     inv_mass, gravity, conn_coef, unbalance_dof, bear_coef, ball_cos, ball_sin)
                for i in range(n_state):
                    tmp[i] = y[i] + 0.5 * dt * k2[i]
                _rhs(tmp, k3, ch, sh, release, ubh,
                     inv_mass, gravity, conn_coef, unbalance_dof, bear_coef, ball_cos, ball_sin)
                for i in range(n_state):
                    tmp[i] = y[i] + dt * k3[i]
                if not split:
                    ei = _apply_events(t + dt, ei, ev_t, ev_w, ev_state, win_ball, depth,
                                       count, release[fault_bearing])
                _rhs(tmp, k4, c1, s1, release, ub1,
                     inv_mass, gravity, conn_coef, unbalance_dof, bear_coef, ball_cos, ball_sin)
                for i in range(n_state):
                    y[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
                for k in range(N_ANGLES):
                    c0[k] = c1[k]
                    s0[k] = s1[k]
                t = t_stop
            if t_stop == t_end:
                break
            ei = _apply_events(t_stop, ei, ev_t, ev_w, ev_state, win_ball, depth,
                               count, release[fault_bearing])
        t = t_end
        for br in range(4):
            dx = y[2 * BEAR_IDX[br, 0]] - y[2 * BEAR_IDX[br, 1]]
            dyy = y[2 * BEAR_IDX[br, 0] + 1] - y[2 * BEAR_IDX[br, 1] + 1]
            if not (math.isfinite(dx) and math.isfinite(dyy)):
                return acc, states, STATUS_NONFINITE, t
            if abs(dx) > max_disp or abs(dyy) > max_disp:
                return acc, states, STATUS_RUNAWAY, t
    return acc, states, STATUS_OK, t
