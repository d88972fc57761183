"""An independent integrator for checking: scipy's solve_ivp on the same right-hand
side, with the defect state taken straight from the kinematics at each time
(MODEL.md §4) rather than from the event list the RK4 kernel walks."""
from __future__ import annotations

import math

import numpy as np
from numba import njit
from scipy.integrate import solve_ivp

from .dynamics import N_DOF, _rhs
from .simulation import Prepared, acc_dofs

TWO_PI = 2.0 * math.pi


@njit(cache=True)
def rhs_at(t, y, angle_rate, angle_phase, win_ball, win_rate, win_offset, win_half, depth,
           fault_bearing, model):
    """dy/dt (44,) at time t (s), every angle and defect window evaluated at t."""
    (inv_mass, gravity, conn_idx, conn_coef, unbalance_amp, unbalance_dof, bear_idx,
     bear_coef, ball_cos, ball_sin) = model
    cos_a = np.cos(angle_rate * t + angle_phase)
    sin_a = np.sin(angle_rate * t + angle_phase)
    release = np.zeros((4, ball_cos.shape[1]))
    for w in range(win_ball.shape[0]):
        u = win_rate[w] * t + win_offset[w]
        wrapped = math.pi - ((math.pi - u) % TWO_PI)
        if abs(wrapped) < win_half[w]:
            release[fault_bearing, win_ball[w]] = depth
    dy = np.empty(2 * N_DOF)
    _rhs(y, dy, cos_a, sin_a, release, inv_mass, gravity, conn_idx, conn_coef,
         unbalance_amp, unbalance_dof, bear_idx, bear_coef, ball_cos, ball_sin)
    return dy


def solve_ivp_accelerations(prep: Prepared, method: str = "DOP853", rtol: float = 1e-10,
                            atol: float = 1e-13) -> tuple[np.ndarray, int]:
    """Accelerations (n_samples, 6) at the prepared scenario's sample times, by solve_ivp.

    The step is capped at one sample and at half the shortest defect window, so
    that no window is stepped over. Returns the accelerations and the number of
    right-hand-side evaluations.
    """
    w = prep.windows
    moving = w.rate != 0
    durations_s = 2 * w.half_width[moving] / np.abs(w.rate[moving])
    max_step = min(1.0 / prep.fs, 0.5 * durations_s.min()) if durations_s.size else 1.0 / prep.fs
    args = (prep.model.angle_rate, prep.model.angle_phase, w.ball, w.rate, w.offset,
            w.half_width, w.depth_m, prep.fault_bearing, prep.model.kernel_args())
    times = prep.sample_times
    sol = solve_ivp(lambda t, y: rhs_at(t, y, *args), (0.0, times[-1]), prep.y0,
                    method=method, rtol=rtol, atol=atol, t_eval=times, max_step=max_step)
    if not sol.success:
        raise RuntimeError(f"solve_ivp failed: {sol.message}")
    dofs = N_DOF + acc_dofs()
    acc = np.array([rhs_at(t, y, *args)[dofs] for t, y in zip(sol.t, sol.y.T)])
    return acc, sol.nfev
