"""Ball-bearing geometry and characteristic frequencies (MODEL.md §3, §5).

Pure functions of the geometry and the two ring speeds; contact angle 0.
"""
from __future__ import annotations

from dataclasses import dataclass
import json
import math


@dataclass(frozen=True)
class Bearing:
    """A deep-groove ball bearing, SI units.

    outer_race_m, inner_race_m: raceway diameters D_o, D_i (m); n_balls: Z;
    contact_stiffness: C_b (N/m^1.5); clearance_m: radial clearance delta_0 (m).
    """

    name: str
    outer_race_m: float
    inner_race_m: float
    n_balls: int
    contact_stiffness: float
    clearance_m: float

    @property
    def ball_m(self) -> float:
        """Ball diameter d = (D_o - D_i) / 2 (m)."""
        return (self.outer_race_m - self.inner_race_m) / 2

    @property
    def pitch_m(self) -> float:
        """Pitch diameter D_p = (D_o + D_i) / 2 (m)."""
        return (self.outer_race_m + self.inner_race_m) / 2

    @property
    def vc_ratio(self) -> float:
        """B_N = Z D_i / (D_o + D_i): varying-compliance order, outer ring fixed."""
        return self.n_balls * self.inner_race_m / (self.outer_race_m + self.inner_race_m)

    @classmethod
    def from_catalog(cls, name: str, entry: dict) -> "Bearing":
        """Build from a validated ``[catalog.NAME]`` table (mm, um units)."""
        return cls(
            name=name,
            outer_race_m=entry["outer_race_diameter_mm"] * 1e-3,
            inner_race_m=entry["inner_race_diameter_mm"] * 1e-3,
            n_balls=int(entry["n_balls"]),
            contact_stiffness=entry["contact_stiffness_n_per_m1p5"],
            clearance_m=entry["clearance_um"] * 1e-6,
        )


def cage_speed(bearing: Bearing, inner: float, outer: float) -> float:
    """Cage speed in the fixed frame, in the units of ``inner``/``outer`` (Hz or rad/s)."""
    d_o, d_i = bearing.outer_race_m, bearing.inner_race_m
    return (inner * d_i + outer * d_o) / (d_o + d_i)


def ball_spin_speed(bearing: Bearing, inner: float, outer: float) -> float:
    """Ball spin speed about its own axis (same units as the ring speeds), >= 0."""
    d, d_p = bearing.ball_m, bearing.pitch_m
    return (d_p / d) * (1 - (d / d_p) ** 2) * abs(inner - outer) / 2


def characteristic_frequencies(bearing: Bearing, f_inner_hz: float, f_outer_hz: float) -> dict:
    """FTF, BPFI, BPFO, BSF and f_VC in Hz for given ring speeds (Hz).

    Returns a dict with keys ``ftf, bpfi, bpfo, bsf, fvc`` in Hz and the same with
    an ``_order`` suffix: each divided by the inner ring's shaft speed (MODEL.md §5).
    """
    d_o, d_i, z = bearing.outer_race_m, bearing.inner_race_m, bearing.n_balls
    f_rel = abs(f_inner_hz - f_outer_hz)
    ftf = cage_speed(bearing, f_inner_hz, f_outer_hz)
    freqs = {
        "ftf": ftf,
        "bpfi": z * f_rel * d_o / (d_o + d_i),
        "bpfo": z * f_rel * d_i / (d_o + d_i),
        "bsf": ball_spin_speed(bearing, f_inner_hz, f_outer_hz),
        "fvc": z * ftf,
    }
    for key in list(freqs):
        freqs[f"{key}_order"] = freqs[key] / f_inner_hz if f_inner_hz else math.nan
    return freqs


# The lines (Hz) of each entry of a record's machine_bearings, after its position
# and bearing_model: the inner ring's speed, then BPFI, BPFO, BSF and FTF.
MACHINE_LINE_FIELDS = ("shaft_hz", "bpfi_hz", "bpfo_hz", "bsf_hz", "ftf_hz")


def machine_bearings(positions: list[tuple[str, Bearing, float, float]]) -> str:
    """The ``machine_bearings`` record column: every bearing a detector may look at,
    whatever the fault, as a JSON list of {position, bearing_model, shaft_hz (the
    inner ring's speed, the spacing of its sidebands), bpfi_hz, bpfo_hz, bsf_hz,
    ftf_hz}. positions: (name, bearing, inner ring Hz, outer ring Hz) each."""
    out = []
    for name, bearing, f_inner_hz, f_outer_hz in positions:
        freqs = {"shaft": f_inner_hz,
                 **characteristic_frequencies(bearing, f_inner_hz, f_outer_hz)}
        out.append({"position": name, "bearing_model": bearing.name,
                    **{field: freqs[field.removesuffix("_hz")] for field in MACHINE_LINE_FIELDS}})
    return json.dumps(out)
