"""Static equilibrium under gravity (docs/model.md §8): the nonlinear contact makes it
a root-finding problem, solved by Newton's method from a linearized guess, each step
lowering the (convex) potential, and by continuation from the plain machine where that
fails; and the model linearized about it, whose eigenvalues say which integrator
steps are stable."""
from __future__ import annotations

import numpy as np
from scipy.linalg import cho_factor, cho_solve
from scipy.optimize import brentq

from .dynamics import accelerations
from .model import GROUND, N_DOF, Model


class EquilibriumError(RuntimeError):
    """No static equilibrium was found."""


def _stiffness_matrix(model: Model) -> np.ndarray:
    """The linear springs as a (22, 22) stiffness matrix (N/m)."""
    k = np.zeros((N_DOF, N_DOF))
    for (a, b), coef in zip(model.conn_idx, model.conn_coef):
        for ax in range(2):
            ia = 2 * a + ax
            k[ia, ia] += coef[ax]
            if b != GROUND:
                ib = 2 * b + ax
                k[ib, ib] += coef[ax]
                k[ia, ib] -= coef[ax]
                k[ib, ia] -= coef[ax]
    return k


def _linear_guess(model: Model, k_bearing: float = 1e8) -> np.ndarray:
    """Displacements with each bearing a linear spring that engages after its clearance."""
    k = _stiffness_matrix(model)
    f = model.gravity.copy()
    for (i, o), (_, d0) in zip(model.bear_idx, model.bear_coef):
        for ax in range(2):
            ii, io = 2 * i + ax, 2 * o + ax
            k[ii, ii] += k_bearing
            k[io, io] += k_bearing
            k[ii, io] -= k_bearing
            k[io, ii] -= k_bearing
        # Spring rest length: the inner ring drops by the clearance before it bears.
        f[2 * i + 1] -= k_bearing * d0
        f[2 * o + 1] += k_bearing * d0
    return _solve(k, f)


def _solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """np.linalg.solve, with a singular or non-finite system as an EquilibriumError."""
    try:
        x = np.linalg.solve(a, b)
    except np.linalg.LinAlgError:
        x = None
    if x is None or not np.isfinite(x).all():
        raise EquilibriumError("no static equilibrium: a singular stiffness matrix; check the "
                               "stiffnesses, clearances, masses and gravity")
    return x


def _static_force(model: Model, release: np.ndarray, angles0: np.ndarray):
    """force(q, v): the net force (22,) in N at displacements q and velocities v, with
    the bearings' angles at angles0 (6,) and no unbalance."""
    mass = 1.0 / model.inv_mass

    def force(q, v=np.zeros(N_DOF)):
        return accelerations(model, q, v, angles0, release) * mass

    return force


def _jacobian(fn, x: np.ndarray, step: float) -> np.ndarray:
    """(22, 22) central differences of fn (22,) -> (22,) about x."""
    jac = np.empty((N_DOF, N_DOF))
    for j in range(N_DOF):
        dx = np.zeros(N_DOF)
        dx[j] = step
        jac[:, j] = (fn(x + dx) - fn(x - dx)) / (2 * step)
    return jac


def static_equilibrium(model: Model, release: np.ndarray, angles0: np.ndarray,
                       tol_n: float = 1e-8, max_iter: int = 60) -> np.ndarray:
    """Displacements q (22,) in m where gravity, springs and contacts balance at t = 0.

    release (4, z_max): the defect's clearance release per ball at t = 0 (m);
    angles0 (6,): the cage and unbalance angles at t = 0 (rad).
    Newton's method starts from a linearized guess. Where it fails, the equilibrium is
    followed (:func:`continued`) from the plain state of the machine, without what the
    run adds to it (the balls' offsets in their pockets, the cage and unbalance
    angles, the defect's release, the static load), as those grow to the run's.
    Raises EquilibriumError, saying how far the continuation got, where it fails.
    """
    try:
        return _newton(model, release, angles0, _linear_guess(model), tol_n, max_iter)
    except EquilibriumError:
        pass
    return continued(model, release, angles0, tol_n, max_iter)


# The continuation's smallest step, as a fraction of the way from the plain state.
MIN_CONTINUATION_STEP = 1.0 / 1024


def continued(model: Model, release: np.ndarray, angles0: np.ndarray,
              tol_n: float = 1e-8, max_iter: int = 60) -> np.ndarray:
    """static_equilibrium by continuation: Newton's method on the plain machine (no ball
    offsets, angles 0, no release, no static load) from the linearized guess, then on
    the states a fraction s of the way to the run's (offsets, angles, release and load
    times s), from the one before, s growing from 0 to 1 in steps that halve where
    Newton's method fails and double where it converges. EquilibriumError, saying how
    far it got, when a step of MIN_CONTINUATION_STEP fails."""
    offsets, load = model.ball_offsets_rad(), model.static_load_n
    turn = np.angle(np.exp(1j * np.asarray(angles0, dtype=float)))   # in (-pi, pi]

    def at(s: float) -> tuple[Model, np.ndarray, np.ndarray]:
        return (model.with_ball_offsets(s * offsets).with_static_load(s * load),
                s * release, s * turn)

    plain = at(0.0)
    q = _newton(*plain, _linear_guess(plain[0]), tol_n, max_iter)
    done, step = 0.0, 1.0
    while done < 1.0:
        target = min(1.0, done + step)
        try:
            q = _newton(*at(target), q, tol_n, max_iter)
        except EquilibriumError:
            step /= 2
            if step < MIN_CONTINUATION_STEP:
                raise EquilibriumError(
                    "no static equilibrium: followed from the plain machine, it is lost "
                    f"{done:.4g} of the way to the run's ball offsets, angles, defect and "
                    "static load; check the stiffnesses, clearances and masses") from None
            continue
        done, step = target, min(2 * step, 1.0)
    return q


def _newton(model: Model, release: np.ndarray, angles0: np.ndarray, q: np.ndarray,
            tol_n: float, max_iter: int) -> np.ndarray:
    """Newton's method for static_equilibrium from the displacements q.

    The static force is minus the gradient of a convex potential (springs, gravity,
    Hertz contacts past their clearance), so its Jacobian is minus a positive
    semi-definite Hessian: each step solves the Hessian, made definite where it is not
    (:func:`_descent`), and is cut back to the least potential along it
    (:func:`_step_length`), so that the potential falls at every step.
    """
    force = _static_force(model, release, angles0)
    scale = np.abs(model.gravity).sum()
    for _ in range(max_iter):
        f = force(q)
        if np.abs(f).max() < tol_n * max(scale, 1.0):
            return q
        hessian = -_jacobian(force, q, 1e-10)
        dq = _descent(0.5 * (hessian + hessian.T), f)
        q = q + _step_length(force, q, dq) * dq
    raise EquilibriumError("no static equilibrium: Newton's method did not converge; "
                           "check the stiffnesses, clearances and masses")


def _descent(hessian: np.ndarray, f: np.ndarray) -> np.ndarray:
    """The Newton step (22,) in m: hessian^-1 f, or, where the Hessian is singular (a
    ring that no ball touches yet, a rotor that hangs on one ball), (hessian + mu I)^-1
    f with the smallest mu, from 1e-9 of its largest diagonal term up by tens, that
    makes it definite: a step along the force that the line search then shortens."""
    mu, top = 0.0, float(np.abs(np.diag(hessian)).max())
    while True:
        try:
            factor = cho_factor(hessian + mu * np.eye(len(f)))
            return cho_solve(factor, f)
        except np.linalg.LinAlgError:
            mu = 1e-9 * top if mu == 0.0 else 10.0 * mu
            if not np.isfinite(mu) or mu > top:
                raise EquilibriumError("no static equilibrium: a singular stiffness "
                                       "matrix; check the stiffnesses, clearances, masses "
                                       "and gravity") from None


def _step_length(force, q: np.ndarray, dq: np.ndarray) -> float:
    """The fraction of the step dq to take from q: the whole step where the potential
    still falls at its end (force . dq >= 0 there), else the point along it where the
    potential stops falling (a root of force(q + s dq) . dq, which falls with s)."""
    def falling(s: float) -> float:
        return float(force(q + s * dq) @ dq)

    if falling(1.0) >= 0:
        return 1.0
    if falling(0.0) <= 0:
        raise EquilibriumError("no static equilibrium: Newton's method found no step "
                               "that lowers the potential; check the stiffnesses, "
                               "clearances and masses")
    return brentq(falling, 0.0, 1.0, xtol=1e-14, rtol=1e-12)


def linear_modes(model: Model, q0: np.ndarray, release: np.ndarray,
                 angles0: np.ndarray) -> np.ndarray:
    """Eigenvalues (44,) in 1/s of the first-order system linearized about the
    displacements q0 (contacts, springs and dampers; the dampers are linear)."""
    force = _static_force(model, release, angles0)
    mass = 1.0 / model.inv_mass
    stiff = _jacobian(force, q0, 1e-10) / mass[:, None]
    damp = _jacobian(lambda v: force(q0, v), np.zeros(N_DOF), 1.0) / mass[:, None]
    state = np.block([[np.zeros((N_DOF, N_DOF)), np.eye(N_DOF)], [stiff, damp]])
    return np.linalg.eigvals(state)
