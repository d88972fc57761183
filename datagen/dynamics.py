"""Numba kernels: the right-hand side of the 22-DOF model and its RK4 integrator.

Plain functions on flat arrays (shapes in the docstrings, SI units); the Python
layer (:mod:`datagen.simulation`) does the bookkeeping. ``MODEL`` below is the
tuple of arrays returned by :meth:`datagen.model.Model.kernel_args`.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

N_DOF = 22
N_ANGLES = 6          # four cage angles, then the HP and LP unbalance angles
STATUS_OK, STATUS_NONFINITE, STATUS_RUNAWAY = 0, 1, 2


@njit(cache=True, fastmath=True, inline="always")
def accelerations(q, v, cos_a, sin_a, release, out, inv_mass, gravity, conn_idx, conn_coef,
                  unbalance_amp, unbalance_dof, bear_idx, bear_coef, ball_cos, ball_sin):
    """Write the 22 accelerations (m/s^2) for displacements q and velocities v (22,).

    cos_a, sin_a (6,): cosine and sine of the cage and unbalance angles at this
    time; release (4, z_max): the defect's clearance release per ball (m); the
    remaining arrays are ``MODEL``.
    """
    for i in range(N_DOF):
        out[i] = gravity[i]
    for n in range(conn_idx.shape[0]):
        a = conn_idx[n, 0]
        b = conn_idx[n, 1]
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
        out[ix] += unbalance_amp[r] * cos_a[4 + r]
        out[ix + 1] += unbalance_amp[r] * sin_a[4 + r]
    n_ball = ball_cos.shape[1]
    for br in range(4):
        ii = 2 * bear_idx[br, 0]
        io = 2 * bear_idx[br, 1]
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
        # Branch-free over a fixed count: padding balls (cos = sin = 0) never touch.
        for j in range(n_ball):
            delta = max(xc * bc[j] + yc * bs[j] - d0 - rel[j], 0.0)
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
def _rhs(y, dy, cos_a, sin_a, release, inv_mass, gravity, conn_idx, conn_coef,
         unbalance_amp, unbalance_dof, bear_idx, bear_coef, ball_cos, ball_sin):
    n = N_DOF
    for i in range(n):
        dy[i] = y[n + i]
    accelerations(y[:n], y[n:], cos_a, sin_a, release, dy[n:], inv_mass, gravity, conn_idx,
                  conn_coef, unbalance_amp, unbalance_dof, bear_idx, bear_coef, ball_cos,
                  ball_sin)


@njit(cache=True, inline="always")
def _rotate(cos_a, sin_a, rot_c, rot_s, out_c, out_s):
    for k in range(N_ANGLES):
        c = cos_a[k] * rot_c[k] - sin_a[k] * rot_s[k]
        s = sin_a[k] * rot_c[k] + cos_a[k] * rot_s[k]
        out_c[k] = c
        out_s[k] = s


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
def integrate(y, h, n_steps, steps_per_sample, first_record_step, n_samples,
              angle_rate, angle_phase, ev_t, ev_w, ev_state, win_ball, fault_bearing,
              depth, count, split, acc_dofs, state_idx, max_disp, model):
    """Fixed-step RK4 from t = 0 over ``n_steps`` steps of ``h`` seconds.

    y (44,): the initial state [q, v], advanced in place. Steps are split at the
    defect windows' event times (ev_t, ev_w, ev_state, sorted) when ``split``;
    otherwise the defect state is taken at each stage's time, as a plain
    fixed-step integrator would. count (z_max,): open windows per ball at t = 0.
    Every ``steps_per_sample`` steps from ``first_record_step`` on, the
    accelerations at acc_dofs and the states at state_idx are recorded.

    Returns (acc (n_samples, len(acc_dofs)), states (n_samples, len(state_idx)),
    status, time of failure): status 1 for a non-finite state, 2 for a bearing
    displacement beyond ``max_disp`` (m).
    """
    (inv_mass, gravity, conn_idx, conn_coef, unbalance_amp, unbalance_dof, bear_idx,
     bear_coef, ball_cos, ball_sin) = model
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
    for k in range(N_ANGLES):
        rc_full[k] = math.cos(angle_rate[k] * h / 2)
        rs_full[k] = math.sin(angle_rate[k] * h / 2)
    ei = 0
    t = 0.0
    for step in range(n_steps):
        t_end = (step + 1) * h
        if step % 256 == 0:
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
                if first and t_stop == t_end:
                    for k in range(N_ANGLES):
                        rc[k] = rc_full[k]
                        rs[k] = rs_full[k]
                else:
                    for k in range(N_ANGLES):
                        rc[k] = math.cos(angle_rate[k] * dt / 2)
                        rs[k] = math.sin(angle_rate[k] * dt / 2)
                _rotate(c0, s0, rc, rs, ch, sh)
                _rotate(ch, sh, rc, rs, c1, s1)
                if not split:
                    ei = _apply_events(t, ei, ev_t, ev_w, ev_state, win_ball, depth,
                                       count, release[fault_bearing])
                _rhs(y, k1, c0, s0, release,
                     inv_mass, gravity, conn_idx, conn_coef, unbalance_amp, unbalance_dof, bear_idx, bear_coef, ball_cos, ball_sin)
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
                _rhs(tmp, k2, ch, sh, release,
                     inv_mass, gravity, conn_idx, conn_coef, unbalance_amp, unbalance_dof, bear_idx, bear_coef, ball_cos, ball_sin)
                for i in range(n_state):
                    tmp[i] = y[i] + 0.5 * dt * k2[i]
                _rhs(tmp, k3, ch, sh, release,
                     inv_mass, gravity, conn_idx, conn_coef, unbalance_amp, unbalance_dof, bear_idx, bear_coef, ball_cos, ball_sin)
                for i in range(n_state):
                    tmp[i] = y[i] + dt * k3[i]
                if not split:
                    ei = _apply_events(t + dt, ei, ev_t, ev_w, ev_state, win_ball, depth,
                                       count, release[fault_bearing])
                _rhs(tmp, k4, c1, s1, release,
                     inv_mass, gravity, conn_idx, conn_coef, unbalance_amp, unbalance_dof, bear_idx, bear_coef, ball_cos, ball_sin)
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
            dx = y[2 * bear_idx[br, 0]] - y[2 * bear_idx[br, 1]]
            dyy = y[2 * bear_idx[br, 0] + 1] - y[2 * bear_idx[br, 1] + 1]
            if not (math.isfinite(dx) and math.isfinite(dyy)):
                return acc, states, STATUS_NONFINITE, t
            if abs(dx) > max_disp or abs(dyy) > max_disp:
                return acc, states, STATUS_RUNAWAY, t
    return acc, states, STATUS_OK, t
