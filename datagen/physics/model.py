"""The 22-DOF model assembled from a validated config, as flat arrays for the kernels.

Bodies (docs/model.md §1), each with an x and a y DOF (index 2*b and 2*b + 1):
rp1, rR1, rL1, wR1, wL1, bR1, bL1, rp2, rR2, rL2, c. A twelfth body, ``GROUND``,
stands for the foundation and absolute dampers; it never moves.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
import math
from typing import TYPE_CHECKING

import numpy as np

from .bearings import Bearing, MachineBearing

if TYPE_CHECKING:
    from .scenario import Scenario

BODIES = ("rp1", "rR1", "rL1", "wR1", "wL1", "bR1", "bL1", "rp2", "rR2", "rL2", "c")
BODY = {name: i for i, name in enumerate(BODIES)}
GROUND = len(BODIES)
N_DOF = 2 * len(BODIES)

# Bearings in kernel order; inner ring body, outer ring body.
BEARING_LOCATIONS = ("support_right", "support_left", "intermediate_right", "intermediate_left")
BEARING_BODIES = (("rR1", "wR1"), ("rL1", "wL1"), ("rR2", "rR1"), ("rL2", "rL1"))
# The linear spring-dampers (docs/model.md §1-2): body a, body b (None: the ground);
# the force on a is -k (q_a - q_b) - c (v_a - v_b).
CONNECTIONS = (("rp1", "rR1"), ("rp1", "rL1"), ("rp1", None), ("rR1", None), ("rL1", None),
               ("rp2", "rR2"), ("rp2", "rL2"), ("rp2", None), ("rR2", None), ("rL2", None),
               ("wR1", "bR1"), ("bR1", "c"), ("wL1", "bL1"), ("bL1", "c"), ("c", None))
# The same as body indices. The kernels (:mod:`.dynamics`) are compiled for them as
# constants: numba's cache does not see an edit here, so clear .numba_cache after one
# (tests/test_dynamics.py's table of springs and dampers fails on a stale kernel).
CONN_IDX = np.array([(BODY[a], GROUND if b is None else BODY[b]) for a, b in CONNECTIONS],
                    dtype=np.int64)
BEAR_IDX = np.array([(BODY[i], BODY[o]) for i, o in BEARING_BODIES], dtype=np.int64)



def ring_orders(location: str, speed_ratio: float) -> tuple[float, float]:
    """(inner, outer) ring speeds of the bearing at ``location`` as orders of the HP
    shaft: a support bearing's inner ring turns with the HP rotor, its outer ring
    stands still; an intermediate bearing's inner ring turns with the LP rotor, its
    outer ring with the HP rotor."""
    return (1.0, 0.0) if location.startswith("support") else (1.0 / speed_ratio, 1.0)


# The measured channels (docs/model.md §7): body and axis.
CHANNELS = {
    "acc_bR1_x": ("bR1", 0), "acc_bR1_y": ("bR1", 1),
    "acc_bL1_x": ("bL1", 0), "acc_bL1_y": ("bL1", 1),
    "acc_c_x": ("c", 0), "acc_c_y": ("c", 1),
}


@dataclass
class Model:
    """Kernel arrays (SI) for one scenario.

    inv_mass (22,) 1/kg; gravity (22,) N, the static loads included; conn_idx (n_conn, 2): the two bodies of
    each linear spring-damper (``GROUND`` for the foundation; CONN_IDX), conn_coef
    (n_conn, 4): kx, ky (N/m), cx, cy (N s/m); unbalance_amp (2,) N on the
    unbalance_dof (2,) (x DOF of rp1, rp2) at operating.hp_speed_hz, from the
    unbalances unbalance_kg_m (2,) (disc mass times eccentricity); bear_idx (4, 2):
    inner and outer ring body of each bearing (BEAR_IDX), bear_coef (4, 2): C_b (N/m^1.5) and
    clearance (m); ball_cos, ball_sin (4, z_max) of each ball's angle in its cage,
    2 pi j / Z, zero for padding balls. The angles that turn (cages, unbalances) are
    the run's :mod:`datagen.physics.kinematics`.
    """

    inv_mass: np.ndarray
    gravity: np.ndarray
    conn_idx: np.ndarray
    conn_coef: np.ndarray
    unbalance_amp: np.ndarray
    unbalance_kg_m: np.ndarray
    unbalance_dof: np.ndarray
    bear_idx: np.ndarray
    bear_coef: np.ndarray
    ball_cos: np.ndarray
    ball_sin: np.ndarray
    bearings: tuple[Bearing, ...]
    ring_speeds_hz: tuple[tuple[float, float], ...]   # (inner, outer) per bearing
    ring_orders: tuple[tuple[float, float], ...]      # the same as orders of the HP speed
    static_load_n: float = 0.0                        # on the HP disc, downwards, in gravity

    def machine_bearings(self) -> list[MachineBearing]:
        """Every bearing position, in BEARING_LOCATIONS order (a record's machine)."""
        return [MachineBearing.of(name, self.bearings[i], *self.ring_orders[i])
                for i, name in enumerate(BEARING_LOCATIONS)]

    def _cage_slots(self) -> tuple[np.ndarray, np.ndarray]:
        """(4, z_max) each ball's nominal angle in its cage, 2 pi j / Z (rad), and
        whether the slot holds a ball (the others pad to z_max)."""
        z = np.array([b.n_balls for b in self.bearings])
        slots = np.arange(self.ball_cos.shape[1])[None, :]
        return 2 * math.pi * slots / z[:, None], slots < z[:, None]

    def with_ball_offsets(self, offsets_rad: np.ndarray) -> "Model":
        """The model with each ball moved by offsets_rad (4, z_max) within its pocket."""
        alpha, real = self._cage_slots()
        return replace(self, ball_cos=np.where(real, np.cos(alpha + offsets_rad), 0.0),
                       ball_sin=np.where(real, np.sin(alpha + offsets_rad), 0.0))

    def ball_offsets_rad(self) -> np.ndarray:
        """(4, z_max) each ball's offset in its pocket (rad; 0 for padding)."""
        alpha, real = self._cage_slots()
        angle = np.arctan2(self.ball_sin, self.ball_cos) - alpha
        return np.where(real, np.angle(np.exp(1j * angle)), 0.0)

    def with_static_load(self, load_n: float) -> "Model":
        """The model with ``load_n`` (N, downwards) on the HP disc instead of its own."""
        gravity = self.gravity.copy()
        gravity[2 * BODY["rp1"] + 1] += self.static_load_n - load_n
        return replace(self, gravity=gravity, static_load_n=load_n)

    def kernel_args(self) -> tuple:
        """The arrays in the order the numba kernels take them (the bodies each
        connection and bearing joins are theirs: CONN_IDX, BEAR_IDX)."""
        return (self.inv_mass, self.gravity, self.conn_coef, self.unbalance_dof,
                self.bear_coef, self.ball_cos, self.ball_sin)

    def steady_unbalance(self) -> np.ndarray:
        """(2, 2): each disc's m e omega^2 and m e alpha (N) at a constant speed."""
        return np.stack([self.unbalance_amp, np.zeros(2)], axis=1)


def build_model(scenario: "Scenario") -> Model:
    """Assemble the kernel arrays of a scenario (:mod:`.scenario`)."""
    m, k, c = scenario.masses, scenario.stiffness, scenario.damping
    loads, op = scenario.loads, scenario.operating
    mass = np.zeros(len(BODIES))
    mass[BODY["rp1"]] = m.hp_disc_kg
    mass[BODY["rR1"]] = mass[BODY["rL1"]] = m.hp_end_kg + m.intermediate_outer_ring_kg
    mass[BODY["wR1"]] = mass[BODY["wL1"]] = m.support_outer_ring_kg
    mass[BODY["bR1"]] = mass[BODY["bL1"]] = m.seat_kg
    mass[BODY["rp2"]] = m.lp_disc_kg
    mass[BODY["rR2"]] = mass[BODY["rL2"]] = m.lp_end_kg
    mass[BODY["c"]] = m.casing_kg

    def iso(value):
        return (value, value)

    # (kx, ky) (N/m), (cx, cy) (N s/m) of each of CONNECTIONS.
    coef = {("rp1", "rR1"): (iso(k.hp_shaft_n_per_m), iso(0.0)),
            ("rp1", "rL1"): (iso(k.hp_shaft_n_per_m), iso(0.0)),
            ("rp1", None): (iso(0.0), iso(c.hp_disc_ns_per_m)),
            ("rR1", None): (iso(0.0), iso(c.hp_end_ns_per_m)),
            ("rL1", None): (iso(0.0), iso(c.hp_end_ns_per_m)),
            ("rp2", "rR2"): (iso(k.lp_shaft_n_per_m), iso(0.0)),
            ("rp2", "rL2"): (iso(k.lp_shaft_n_per_m), iso(0.0)),
            ("rp2", None): (iso(0.0), iso(c.lp_disc_ns_per_m)),
            ("rR2", None): (iso(0.0), iso(c.lp_end_ns_per_m)),
            ("rL2", None): (iso(0.0), iso(c.lp_end_ns_per_m)),
            ("c", None): ((k.casing_foundation_h_n_per_m, k.casing_foundation_v_n_per_m),
                          (c.casing_foundation_h_ns_per_m, c.casing_foundation_v_ns_per_m))}
    for side in "RL":
        coef[f"w{side}1", f"b{side}1"] = ((k.support_h_n_per_m, k.support_v_n_per_m),
                                          (c.support_h_ns_per_m, c.support_v_ns_per_m))
        coef[f"b{side}1", "c"] = ((k.seat_casing_h_n_per_m, k.seat_casing_v_n_per_m),
                                  (c.seat_casing_h_ns_per_m, c.seat_casing_v_ns_per_m))

    gravity = np.zeros(N_DOF)
    gravity[1::2] = -mass * loads.gravity_m_per_s2
    gravity[2 * BODY["rp1"] + 1] -= loads.hp_static_load_n

    omega1 = 2 * math.pi * op.hp_speed_hz
    omega2 = omega1 / op.speed_ratio
    f1, f2 = op.hp_speed_hz, op.hp_speed_hz / op.speed_ratio
    bearings = tuple(scenario.bearing_at(location) for location in BEARING_LOCATIONS)
    orders = tuple(ring_orders(location, op.speed_ratio) for location in BEARING_LOCATIONS)
    z_max = max(b.n_balls for b in bearings)
    ball_cos = np.zeros((4, z_max))
    ball_sin = np.zeros((4, z_max))
    for i, b in enumerate(bearings):
        alpha = 2 * math.pi * np.arange(b.n_balls) / b.n_balls
        ball_cos[i, :b.n_balls] = np.cos(alpha)
        ball_sin[i, :b.n_balls] = np.sin(alpha)
    unbalance = np.array([mass[BODY["rp1"]] * loads.hp_eccentricity_m,
                          mass[BODY["rp2"]] * loads.lp_eccentricity_m])

    return Model(
        inv_mass=np.repeat(1.0 / mass, 2),
        gravity=gravity,
        conn_idx=CONN_IDX.copy(),
        conn_coef=np.array([(*coef[pair][0], *coef[pair][1]) for pair in CONNECTIONS], dtype=float),
        unbalance_amp=np.array([
            mass[BODY["rp1"]] * loads.hp_eccentricity_m * omega1 ** 2,
            mass[BODY["rp2"]] * loads.lp_eccentricity_m * omega2 ** 2]),
        unbalance_kg_m=unbalance,
        unbalance_dof=np.array([2 * BODY["rp1"], 2 * BODY["rp2"]], dtype=np.int64),
        bear_idx=BEAR_IDX.copy(),
        bear_coef=np.array([(b.contact_stiffness, b.clearance_m) for b in bearings]),
        ball_cos=ball_cos,
        ball_sin=ball_sin,
        bearings=bearings,
        ring_speeds_hz=tuple((f1, 0.0) if location.startswith("support") else (f2, f1)
                             for location in BEARING_LOCATIONS),
        ring_orders=orders,
        static_load_n=loads.hp_static_load_n,
    )
