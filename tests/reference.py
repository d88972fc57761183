"""An independent integrator for checking the simulator: scipy's solve_ivp on the same
forces (the kernel's ``_accelerations``), with every angle and the defect state taken
straight from the kinematics at each time (docs/model.md §4, §10) rather than from the
rotations and the event list the RK4 kernel walks."""
from __future__ import annotations

import math

import numpy as np
from numba import njit
from scipy.integrate import solve_ivp

from datagen.physics.dynamics import N_ANGLES, N_DOF, _accelerations
from datagen.physics.simulation import Prepared, acc_dofs

TWO_PI = 2.0 * math.pi


@njit(cache=True, inline="always")
def _cubic(c, u):
    return c[0] + u * (c[1] + u * (c[2] + u * c[3]))


@njit(cache=True, inline="always")
def _piece(knots, t):
    i = np.searchsorted(knots, t, side="right") - 1
    return min(max(i, 0), knots.shape[0] - 2)


@njit(cache=True)
def rhs_at(t, y, knot_s, angle_coef, speed_coef, kg_m, win_knots, win_coef, win_ball,
           win_offset, win_half, depth, fault_bearing, model):
    """dy/dt (44,) at time t (s), every angle, speed and defect window evaluated at t."""
    inv_mass, gravity, conn_coef, unbalance_dof, bear_coef, ball_cos, ball_sin = model
    seg = _piece(knot_s, t)
    u = t - knot_s[seg]
    cos_a = np.empty(N_ANGLES)
    sin_a = np.empty(N_ANGLES)
    for k in range(N_ANGLES):
        angle = _cubic(angle_coef[seg, :, k], u)
        cos_a[k] = math.cos(angle)
        sin_a[k] = math.sin(angle)
    unbalance = np.empty((2, 2))
    for r in range(2):
        omega = speed_coef[seg, r, 0] + speed_coef[seg, r, 1] * u
        unbalance[r, 0] = kg_m[r] * omega * omega
        unbalance[r, 1] = kg_m[r] * speed_coef[seg, r, 1]
    w_seg = _piece(win_knots, t)
    track = _cubic(win_coef[w_seg], t - win_knots[w_seg])
    release = np.zeros((4, ball_cos.shape[1]))
    for w in range(win_ball.shape[0]):
        v = track + win_offset[w]
        wrapped = math.pi - ((math.pi - v) % TWO_PI)
        if abs(wrapped) < win_half[w]:
            release[fault_bearing, win_ball[w]] = depth
    dy = np.empty(2 * N_DOF)
    dy[:N_DOF] = y[N_DOF:]
    _accelerations(y[:N_DOF], y[N_DOF:], cos_a, sin_a, release, unbalance, dy[N_DOF:], False,
                   inv_mass, gravity, conn_coef, unbalance_dof, bear_coef, ball_cos, ball_sin)
    return dy


def _shortest_window_s(prep: Prepared) -> float:
    """The shortest time between two events of one window (s), inf without events."""
    times, index, _ = prep.events
    gaps = [np.diff(times[index == w]) for w in np.unique(index)]
    gaps = np.concatenate(gaps) if gaps else np.zeros(0)
    return float(gaps.min()) if gaps.size else math.inf


def solve_ivp_accelerations(prep: Prepared, method: str = "DOP853", rtol: float = 1e-10,
                            atol: float = 1e-13) -> tuple[np.ndarray, int]:
    """Accelerations (n_samples, 6) at the prepared scenario's sample times, by solve_ivp.

    The step is capped at one sample and at half the shortest defect window, so that
    no window is stepped over, and the integration restarts at every knot of the
    kinematics (where the angular accelerations jump). Returns the accelerations and
    the number of right-hand-side evaluations.
    """
    w = prep.windows
    max_step = min(1.0 / prep.fs, 0.5 * _shortest_window_s(prep))
    _, knot_s, angle_coef, speed_coef, _ = prep.kinematics.kernel_tracks(prep.steps_per_sample)
    args = (knot_s, angle_coef, speed_coef, prep.model.unbalance_kg_m, w.track.knots_s,
            w.track.coef, w.ball, w.offset, w.half_width, w.depth_m, prep.fault_bearing,
            prep.model.kernel_args())
    times = prep.sample_times
    breaks = np.unique(np.concatenate([knot_s[knot_s < times[-1]], [0.0, times[-1]]]))
    y, nfev, out_t, out_y = prep.y0, 0, [], []
    for start, stop in zip(breaks[:-1], breaks[1:]):
        inside = times[(times >= start) & (times < stop)]
        sol = solve_ivp(lambda t, z: rhs_at(t, z, *args), (start, stop), y, method=method,
                        rtol=rtol, atol=atol, t_eval=np.append(inside, stop),
                        max_step=max_step)
        if not sol.success:
            raise RuntimeError(f"solve_ivp failed: {sol.message}")
        nfev += sol.nfev
        out_t.append(sol.t[:-1])
        out_y.append(sol.y.T[:-1])
        y = sol.y[:, -1]
    out_t.append(times[-1:])            # the last sample ends the last piece
    out_y.append(y[None, :])
    dofs = N_DOF + acc_dofs()
    acc = np.array([rhs_at(t, z, *args)[dofs] for t, z in
                    zip(np.concatenate(out_t), np.concatenate(out_y))])
    return acc, nfev


@njit(cache=True)
def _plain_rhs(y, angles, unbalance, release, force, dy, inv_mass, gravity, conn_idx,
               conn_coef, unbalance_dof, bear_idx, bear_coef, ball_angle, n_balls):
    """dy/dt (44,) written out plainly: every spring and damper, each disc's unbalance,
    and each ball of each bearing at its own angle (cage angle plus its place in the
    cage), with its cosine and sine taken there; force (22,) is work space."""
    n = N_DOF
    for i in range(n):
        dy[i] = y[n + i]
        force[i] = gravity[i]
    for c in range(conn_idx.shape[0]):
        a, b = conn_idx[c, 0], conn_idx[c, 1]
        for axis in range(2):
            ia = 2 * a + axis
            dq, dv = y[ia], y[n + ia]
            if b < n // 2:                      # to another body, not the ground
                ib = 2 * b + axis
                dq -= y[ib]
                dv -= y[n + ib]
            f = conn_coef[c, axis] * dq + conn_coef[c, 2 + axis] * dv
            force[ia] -= f
            if b < n // 2:
                force[2 * b + axis] += f
    for r in range(2):
        ix = unbalance_dof[r]
        phi = angles[4 + r]
        force[ix] += unbalance[r, 0] * math.cos(phi) + unbalance[r, 1] * math.sin(phi)
        force[ix + 1] += unbalance[r, 0] * math.sin(phi) - unbalance[r, 1] * math.cos(phi)
    for br in range(4):
        ii, io = 2 * bear_idx[br, 0], 2 * bear_idx[br, 1]
        x = y[ii] - y[io]
        z = y[ii + 1] - y[io + 1]
        fx = 0.0
        fz = 0.0
        for j in range(n_balls[br]):
            theta = angles[br] + ball_angle[br, j]
            cos_t, sin_t = math.cos(theta), math.sin(theta)
            delta = x * cos_t + z * sin_t - bear_coef[br, 1] - release[br, j]
            if delta > 0.0:
                f = bear_coef[br, 0] * delta ** 1.5
                fx += f * cos_t
                fz += f * sin_t
        force[ii] -= fx
        force[ii + 1] -= fz
        force[io] += fx
        force[io + 1] += fz
    for i in range(n):
        dy[n + i] = force[i] * inv_mass[i]


@njit(cache=True)
def _plain_stage(y, t, seg, knot_s, angle_coef, speed_coef, kg_m, release, work, dy, model):
    """dy (44,) at time t (s) on piece seg of the kinematics: the angles and the discs'
    speeds evaluated there; work = (angles (6,), unbalance (2, 2), force (22,))."""
    angles, unbalance, force = work
    u = t - knot_s[seg]
    for k in range(N_ANGLES):
        angles[k] = _cubic(angle_coef[seg, :, k], u)
    for r in range(2):
        omega = speed_coef[seg, r, 0] + speed_coef[seg, r, 1] * u
        unbalance[r, 0] = kg_m[r] * omega * omega
        unbalance[r, 1] = kg_m[r] * speed_coef[seg, r, 1]
    _plain_rhs(y, angles, unbalance, release, force, dy, *model)


@njit(cache=True)
def _plain_rk4(y, h, n_steps, steps_per_sample, first_record_step, n_samples, knot_step,
               knot_s, angle_coef, speed_coef, kg_m, ev_t, ev_w, win_ball, ev_state,
               fault_bearing, depth, count, dofs, model):
    n_state = 2 * N_DOF
    acc = np.zeros((n_samples, dofs.shape[0]))
    release = np.zeros((4, model[7].shape[1]))
    for b in range(count.shape[0]):
        if count[b] > 0:
            release[fault_bearing, b] = depth
    k1, k2, k3, k4, stage = (np.empty(n_state), np.empty(n_state), np.empty(n_state),
                             np.empty(n_state), np.empty(n_state))
    args = (knot_s, angle_coef, speed_coef, kg_m, release,
            (np.empty(N_ANGLES), np.empty((2, 2)), np.empty(N_DOF)))
    seg = 0
    ei = 0
    t = 0.0
    for step in range(n_steps):
        t_end = (step + 1) * h
        while knot_step[seg + 1] <= step:
            seg += 1
        first = True
        while True:
            # The step ends at t_end or at the next defect event, whichever comes first.
            t_stop = t_end
            if ei < ev_t.shape[0] and ev_t[ei] < t_end:
                t_stop = ev_t[ei]
            dt = t_stop - t
            if dt > 0.0:
                _plain_stage(y, t, seg, *args, k1, model)
                if first and step >= first_record_step and \
                        (step - first_record_step) % steps_per_sample == 0:
                    row = (step - first_record_step) // steps_per_sample
                    for i in range(dofs.shape[0]):
                        acc[row, i] = k1[N_DOF + dofs[i]]
                first = False
                for i in range(n_state):
                    stage[i] = y[i] + 0.5 * dt * k1[i]
                _plain_stage(stage, t + 0.5 * dt, seg, *args, k2, model)
                for i in range(n_state):
                    stage[i] = y[i] + 0.5 * dt * k2[i]
                _plain_stage(stage, t + 0.5 * dt, seg, *args, k3, model)
                for i in range(n_state):
                    stage[i] = y[i] + dt * k3[i]
                _plain_stage(stage, t + dt, seg, *args, k4, model)
                for i in range(n_state):
                    y[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
                t = t_stop
            if t_stop == t_end:
                break
            while ei < ev_t.shape[0] and ev_t[ei] <= t_stop:
                ball = win_ball[ev_w[ei]]
                count[ball] += 1 if ev_state[ei] == 1 else -1
                release[fault_bearing, ball] = depth if count[ball] > 0 else 0.0
                ei += 1
        t = t_end
        for i in range(n_state):
            if not math.isfinite(y[i]):
                raise FloatingPointError("the plain RK4's state became non-finite")
    return acc


def plain_rk4_accelerations(prep: Prepared) -> np.ndarray:
    """Accelerations (n_samples, 6) of a prepared scenario by a textbook RK4: the same
    step, split at the same defect events as the simulator's, but every stage evaluates
    the whole right-hand side afresh from the kinematics at its time (each ball's angle,
    cosine and sine; the unbalances), with nothing carried across stages or steps."""
    model = prep.model
    ball_angle = np.arctan2(model.ball_sin, model.ball_cos)
    n_balls = np.array([b.n_balls for b in model.bearings], dtype=np.int64)
    knot_step, knot_s, angle_coef, speed_coef, _ = prep.kinematics.kernel_tracks(
        prep.steps_per_sample)
    ev_t, ev_w, ev_state = prep.events
    plain_model = (model.inv_mass, model.gravity, model.conn_idx, model.conn_coef,
                   model.unbalance_dof, model.bear_idx, model.bear_coef, ball_angle, n_balls)
    return _plain_rk4(prep.y0.copy(), prep.step_s, prep.n_steps, prep.steps_per_sample,
                      prep.n_settle * prep.steps_per_sample, prep.n_samples, knot_step,
                      knot_s, angle_coef, speed_coef, model.unbalance_kg_m, ev_t, ev_w,
                      prep.windows.ball, ev_state, prep.fault_bearing, prep.windows.depth_m,
                      prep.open_count.copy(), acc_dofs(), plain_model)
