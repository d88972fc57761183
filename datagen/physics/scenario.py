"""A scenario, typed: every parameter of the model (docs/model.md), one frozen dataclass per
section of a config, each key declared once with its type and allowed values.

:meth:`Scenario.from_tree` checks a full tree (the paper defaults with a config and
its overrides on top: :func:`datagen.config.load_config`) once, keys, ranges, the
rules across keys and the fault, and returns the typed scenario the physics reads.
Units are in the key names; the model converts them to SI (:mod:`.model`).
"""
from __future__ import annotations

import dataclasses
from dataclasses import asdict, dataclass
import functools
import math
from typing import Any

from ..validation import (PHASE_DEG, SEED, SIMULATED_RATE_HZ, ConfigError, Field, check_table,
                          check_value, declared, declared_fields)
from .bearings import Bearing
from .faults import FAULT_TYPES, HEALTHY, canonical_fault_type, check_lines, fault_kind
from .model import BEARING_LOCATIONS, ring_orders
from .speed import PROFILES, profile_of

def _positive(high: float) -> Any:
    return declared(float, 1e-12, high)


def _nonneg(high: float) -> Any:
    return declared(float, 0.0, high)


def _phase() -> Any:
    return declared(float, *PHASE_DEG)


def _seed() -> Any:
    return declared(int, *SEED, run_seed=True)


def _hz() -> Any:
    return declared(float, 1.0, 1e6)


@dataclass(frozen=True)
class Operating:
    hp_speed_hz: float = declared(float, 1.0, 500.0)
    speed_ratio: float = declared(float, 1.01, 10.0)
    cage_phase_deg: float = _phase()


@dataclass(frozen=True)
class Masses:
    hp_disc_kg: float = _positive(1e4)
    hp_end_kg: float = _positive(1e4)
    intermediate_outer_ring_kg: float = _positive(1e4)
    support_outer_ring_kg: float = _positive(1e4)
    seat_kg: float = _positive(1e4)
    lp_disc_kg: float = _positive(1e4)
    lp_end_kg: float = _positive(1e4)
    casing_kg: float = _positive(1e4)


@dataclass(frozen=True)
class Stiffness:
    hp_shaft_n_per_m: float = _positive(1e13)
    lp_shaft_n_per_m: float = _positive(1e13)
    support_h_n_per_m: float = _positive(1e13)
    support_v_n_per_m: float = _positive(1e13)
    seat_casing_h_n_per_m: float = _positive(1e13)
    seat_casing_v_n_per_m: float = _positive(1e13)
    casing_foundation_h_n_per_m: float = _positive(1e13)
    casing_foundation_v_n_per_m: float = _positive(1e13)


@dataclass(frozen=True)
class Damping:
    hp_disc_ns_per_m: float = _nonneg(1e8)
    hp_end_ns_per_m: float = _nonneg(1e8)
    lp_disc_ns_per_m: float = _nonneg(1e8)
    lp_end_ns_per_m: float = _nonneg(1e8)
    support_h_ns_per_m: float = _nonneg(1e8)
    support_v_ns_per_m: float = _nonneg(1e8)
    seat_casing_h_ns_per_m: float = _nonneg(1e8)
    seat_casing_v_ns_per_m: float = _nonneg(1e8)
    casing_foundation_h_ns_per_m: float = _nonneg(1e8)
    casing_foundation_v_ns_per_m: float = _nonneg(1e8)


@dataclass(frozen=True)
class Loads:
    """Gravity, the discs' unbalances and a static radial load on the HP disc (a belt or
    gear load, downward), which with the bearings' clearance or preload sets how many
    balls carry the load."""

    gravity_m_per_s2: float = _nonneg(100.0)
    hp_eccentricity_m: float = _nonneg(1e-2)
    lp_eccentricity_m: float = _nonneg(1e-2)
    hp_unbalance_phase_deg: float = _phase()
    lp_unbalance_phase_deg: float = _phase()
    hp_static_load_n: float = _nonneg(1e6)


# A bearing's contact stiffness grows as its ball diameter to this power (the law that
# takes the paper's JIS6306 to its SKF6002; configs/bearings.toml).
STIFFNESS_SIZE_POWER = 0.396


@dataclass(frozen=True)
class Bearings:
    """The catalog names of the bearings at the support and intermediate positions;
    each scaled in size (every diameter x its size_scale, the contact stiffness x
    size_scale^STIFFNESS_SIZE_POWER), so that a machine's bearing may lie between the
    catalog's; and what a machine's fit makes of the catalog's clearance
    (clearance_scale x it + clearance_shift_um: a negative result is a preload) and
    contact stiffness (stiffness_scale x it)."""

    support: str = declared(str)
    intermediate: str = declared(str)
    support_size_scale: float = declared(float, 0.2, 5.0)
    intermediate_size_scale: float = declared(float, 0.2, 5.0)
    clearance_scale: float = _nonneg(100.0)
    clearance_shift_um: float = declared(float, -200.0, 500.0)
    stiffness_scale: float = declared(float, 0.1, 10.0)


@dataclass(frozen=True)
class Fault:
    type: str = declared(str, choices=FAULT_TYPES, canonical=canonical_fault_type)
    location: str = declared(str, choices=BEARING_LOCATIONS)
    width_mm: float = _nonneg(20.0)
    depth_mm: float = _nonneg(20.0)
    phase_deg: float = _phase()

    @property
    def healthy(self) -> bool:
        return self.type == HEALTHY


@dataclass(frozen=True)
class Simulation:
    """The record (fs_hz: its rate) and the integrator: the dynamics run at oversample
    x fs_hz, or the smallest multiple of fs_hz at or above min_internal_fs_hz if that is
    more (steps_per_sample steps a sample of that rate) and, faster than fs_hz, the
    measured channels pass an anti-alias filter before they are sampled at fs_hz, as a
    converter does."""

    duration_s: float = declared(float, 1e-3, 600.0)
    settle_s: float = _nonneg(60.0)
    fs_hz: float = declared(float, *SIMULATED_RATE_HZ)
    steps_per_sample: int = declared(int, 1, 64)
    split_at_defect_edges: bool = declared(bool)
    max_displacement_m: float = declared(float, 1e-6, 1.0)
    oversample: int = declared(int, 1, 16)
    min_internal_fs_hz: float = _nonneg(1e6)

    @property
    def internal_factor(self) -> int:
        """How many times faster than fs_hz the dynamics are recorded: oversample, or
        more where min_internal_fs_hz asks for it."""
        return max(self.oversample, math.ceil(self.min_internal_fs_hz / self.fs_hz))

    @property
    def internal_fs_hz(self) -> float:
        """The rate the dynamics are recorded at (Hz)."""
        return self.fs_hz * self.internal_factor

    @property
    def n_samples(self) -> int:
        """Samples of the record at fs_hz."""
        return round(self.duration_s * self.fs_hz)

    @property
    def step_s(self) -> float:
        """The integrator's step (s)."""
        return 1.0 / (self.internal_fs_hz * self.steps_per_sample)


@dataclass(frozen=True)
class Speed:
    """The HP shaft's speed profile (docs/model.md §10.2, :mod:`.speed`)."""

    profile: str = declared(str, choices=tuple(PROFILES))
    ramp_end_factor: float = _nonneg(10.0)
    sine_depth: float = declared(float, 0.0, 0.99)
    sine_hz: float = _nonneg(1000.0)
    sine_phase_deg: float = _phase()
    table_file: str = declared(str)


@dataclass(frozen=True)
class Slip:
    """The rolling elements' slip (docs/model.md §10.1, :mod:`.slip`)."""

    mean: float = declared(float, 0.0, 0.5)
    std: float = declared(float, 0.0, 0.1)
    correlation_revs: float = declared(float, 0.01, 1000.0)
    pocket_clearance_mm: float = _nonneg(5.0)
    seed: int = _seed()


@dataclass(frozen=True)
class Measurement:
    """Each channel's sensor and mount (docs/model.md §10.4, :mod:`.measurement`)."""

    resonances: int = declared(int, 0, 3)
    resonance_low_hz: float = _hz()
    resonance_high_hz: float = _hz()
    q_low: float = declared(float, 0.5, 1000.0)
    q_high: float = declared(float, 0.5, 1000.0)
    amplification_low: float = _nonneg(1000.0)
    amplification_high: float = _nonneg(1000.0)
    highpass_low_hz: float = _nonneg(1000.0)
    highpass_high_hz: float = _nonneg(1000.0)
    gain_low_db: float = declared(float, -60.0, 60.0)
    gain_high_db: float = declared(float, -60.0, 60.0)
    bits_low: int = declared(int, 0, 32)
    bits_high: int = declared(int, 0, 32)
    clip_level_low: float = _nonneg(1000.0)
    clip_level_high: float = _nonneg(1000.0)
    seed: int = _seed()

    @property
    def on(self) -> bool:
        return (self.resonances > 0 or self.highpass_high_hz > 0
                or self.gain_low_db != 0 or self.gain_high_db != 0
                or self.bits_high > 0 or self.clip_level_high > 0)


INTERFERENCE_REFERENCES = ("record", "healthy")


@dataclass(frozen=True)
class Interference:
    """Non-fault sources added to each channel (docs/model.md §10.4, :mod:`.measurement`)."""

    shaft_harmonics: int = declared(int, 0, 50)
    shaft_rel: float = _nonneg(100.0)
    mesh_teeth: int = declared(int, 0, 1000)
    mesh_rel: float = _nonneg(100.0)
    mesh_sideband_rel: float = _nonneg(10.0)
    line_hz: float = _nonneg(1000.0)
    line_harmonics: int = declared(int, 1, 50)
    line_rel: float = _nonneg(100.0)
    impulse_rate_hz: float = _nonneg(1000.0)
    impulse_rel: float = _nonneg(1000.0)
    impulse_low_hz: float = _hz()
    impulse_high_hz: float = _hz()
    impulse_decay_low_ms: float = declared(float, 0.01, 1000.0)
    impulse_decay_high_ms: float = declared(float, 0.01, 1000.0)
    # What a healthy machine adds besides (datagen.physics.interference.HealthySpec).
    modulation_depth: float = declared(float, 0.0, 1.0)
    modulation_harmonics: int = declared(int, 0, 20)
    looseness_rel: float = _nonneg(1000.0)
    looseness_jitter: float = declared(float, 0.0, 0.5)
    process_noise_rel: float = _nonneg(100.0)
    process_noise_low_hz: float = _hz()
    process_noise_high_hz: float = _hz()
    distractor_rel: float = _nonneg(1000.0)
    distractor_modulation: float = declared(float, 0.0, 1.0)
    # What the amplitudes are relative to: each channel's RMS as sensed, of the record
    # itself, or of the same run without its defect (docs/model.md §10.4).
    reference: str = declared(str, choices=INTERFERENCE_REFERENCES)
    seed: int = _seed()

    @property
    def tones_on(self) -> bool:
        """Whether tones or Poisson impulses are added."""
        return ((self.shaft_harmonics > 0 and self.shaft_rel > 0)
                or (self.mesh_teeth > 0 and self.mesh_rel > 0)
                or (self.line_hz > 0 and self.line_rel > 0)
                or (self.impulse_rate_hz > 0 and self.impulse_rel > 0))

    @property
    def healthy_on(self) -> bool:
        """Whether the healthy machine's modulation, impacts, noise or distractor are."""
        return ((self.modulation_depth > 0 and self.modulation_harmonics > 0)
                or self.looseness_rel > 0 or self.process_noise_rel > 0
                or self.distractor_rel > 0 or self.distractor_modulation > 0)

    @property
    def on(self) -> bool:
        return self.tones_on or self.healthy_on


@dataclass(frozen=True)
class CatalogEntry:
    """A bearing of the catalog: raceway diameters (contact angle 0), balls, the Hertz
    contact's stiffness and the radial clearance (negative: a preload, every ball
    loaded at rest)."""

    outer_race_diameter_mm: float = declared(float, 1.0, 2000.0)
    inner_race_diameter_mm: float = declared(float, 0.5, 2000.0)
    n_balls: int = declared(int, 3, 100)
    contact_stiffness_n_per_m1p5: float = declared(float, 1e6, 1e13)
    clearance_um: float = declared(float, -100.0, 500.0)     # below 0: a preload

    def bearing(self, name: str) -> Bearing:
        """The bearing in SI units (:class:`~.bearings.Bearing`)."""
        return Bearing(name=name, outer_race_m=self.outer_race_diameter_mm * 1e-3,
                       inner_race_m=self.inner_race_diameter_mm * 1e-3,
                       n_balls=int(self.n_balls),
                       contact_stiffness=self.contact_stiffness_n_per_m1p5,
                       clearance_m=self.clearance_um * 1e-6)


# The sections of a scenario, in the order of configs/paper.toml.
SECTIONS: dict[str, type] = {
    "operating": Operating, "masses": Masses, "stiffness": Stiffness, "damping": Damping,
    "loads": Loads, "bearings": Bearings, "fault": Fault, "simulation": Simulation,
    "speed": Speed, "slip": Slip, "measurement": Measurement, "interference": Interference,
}
# Every key of every section, and of a catalog entry: section -> key -> Field.
SCHEMA: dict[str, dict[str, Field]] = {name: declared_fields(cls)
                                       for name, cls in SECTIONS.items()}
CATALOG_FIELDS: dict[str, Field] = declared_fields(CatalogEntry)
# Keys that bound a range drawn from: low must not exceed high.
RANGE_PAIRS = tuple((section, f"{name}_low{unit}", f"{name}_high{unit}") for section, name, unit in (
    ("measurement", "resonance", "_hz"), ("measurement", "q", ""),
    ("measurement", "amplification", ""), ("measurement", "highpass", "_hz"),
    ("measurement", "gain", "_db"), ("measurement", "bits", ""),
    ("measurement", "clip_level", ""), ("interference", "impulse", "_hz"),
    ("interference", "impulse_decay", "_ms"), ("interference", "process_noise", "_hz")))
RESONANCE_MAX_FRACTION = 0.4    # of simulation.fs_hz, for resonances and impulses


@dataclass(frozen=True)
class Scenario:
    """Every parameter of one simulation, checked (:meth:`from_tree`)."""

    operating: Operating
    masses: Masses
    stiffness: Stiffness
    damping: Damping
    loads: Loads
    bearings: Bearings
    fault: Fault
    simulation: Simulation
    speed: Speed
    slip: Slip
    measurement: Measurement
    interference: Interference
    catalog: dict[str, CatalogEntry]

    @classmethod
    def from_tree(cls, tree: dict) -> "Scenario":
        """The scenario of a full config tree (sections of plain dicts, every key
        given); ConfigError in one line naming the first problem."""
        sections: dict[str, Any] = {}
        for name, value in tree.items():
            if name == "catalog":
                sections[name] = _catalog(value)
            elif name not in SECTIONS:
                raise ConfigError(f"unknown section [{name}]: expected one of "
                                  + ", ".join([*SECTIONS, "catalog"]))
            else:
                if not isinstance(value, dict):
                    raise ConfigError(f"{name} = {value!r}: expected a table")
                sections[name] = SECTIONS[name](**check_table(name, value, SCHEMA[name]))
        for name in SECTIONS:
            if name not in sections:
                raise ConfigError(f"missing section [{name}]")
        return cls(**{**sections, "catalog": sections.get("catalog", {})})

    def __post_init__(self) -> None:
        problem = self.problem()
        if problem:
            raise ConfigError(problem)

    def to_tree(self) -> dict:
        """The scenario as a tree of plain dicts (JSON-ready, the form a config has)."""
        tree = {name: asdict(getattr(self, name)) for name in SECTIONS}
        return {**tree, "catalog": {name: asdict(entry) for name, entry in self.catalog.items()}}

    def get(self, dotted: str) -> Any:
        """The value at ``section.key`` or ``catalog.NAME.key``."""
        parts = dotted.split(".")
        if parts[0] == "catalog":
            return getattr(self.catalog[parts[1]], parts[2])
        return getattr(getattr(self, parts[0]), parts[1])

    def sections(self) -> dict[str, Any]:
        """Its sections by name, ``catalog`` included (what :func:`with_values` takes)."""
        return {name: getattr(self, name) for name in (*SECTIONS, "catalog")}

    def with_values(self, values: dict[str, Any]) -> "Scenario":
        """This scenario with dotted keys set, each value checked against its key and
        every rule across keys checked again: the scenario
        :func:`datagen.config.load_config` gives for these overrides on this one.

        Parameters
        ----------
        values : dict
            Dotted keys (``section.key`` or ``catalog.NAME.key``) to values.

        Returns
        -------
        Scenario

        Raises
        ------
        ConfigError
            In one line naming the first bad key, value or rule.

        Examples
        --------
        >>> from datagen.config import load_config
        >>> load_config(None).with_values({"fault.type": "ball"}).fault.type
        'rolling_element'
        """
        return Scenario(**with_values(self.sections(), checked_values(values)))

    def replace(self, **sections) -> "Scenario":
        """This scenario with some sections replaced, every key checked again."""
        changed = {name: ({k: asdict(v) for k, v in value.items()} if name == "catalog"
                          else asdict(value)) for name, value in sections.items()}
        return Scenario.from_tree({**self.to_tree(), **changed})

    # ------------------------------------------------------------------ derived

    def bearing(self, role: str) -> Bearing:
        """The bearing at a role (``support``, ``intermediate``) in SI units, as the
        machine's fit leaves it (the [bearings] scales and shift)."""
        name, fit = getattr(self.bearings, role), self.bearings
        bearing = self.catalog[name].bearing(name)
        size = getattr(fit, f"{role}_size_scale")
        return dataclasses.replace(
            bearing, outer_race_m=bearing.outer_race_m * size,
            inner_race_m=bearing.inner_race_m * size,
            clearance_m=bearing.clearance_m * fit.clearance_scale
            + fit.clearance_shift_um * 1e-6,
            contact_stiffness=bearing.contact_stiffness * fit.stiffness_scale
            * size ** STIFFNESS_SIZE_POWER)

    def bearing_at(self, location: str) -> Bearing:
        """The bearing at a position of BEARING_LOCATIONS."""
        return self.bearing("support" if location.startswith("support") else "intermediate")

    @property
    def steady(self) -> bool:
        """Whether every rate of the run is constant (no speed profile, no fluctuating
        slip): its angles are then linear in time."""
        return profile_of(self.speed).constant and self.slip.std == 0.0

    def top_speed_hz(self) -> float:
        """The highest HP speed (Hz) of the record, settle time included."""
        return profile_of(self.speed).top_speed_hz(
            self.speed, self.operating.hp_speed_hz, -self.simulation.settle_s,
            self.simulation.duration_s)

    # ------------------------------------------------------------------ rules

    def problem(self) -> str | None:
        """The first rule across keys that the scenario breaks, in one line naming its
        keys, or None: bearings from the catalog, ranges whose low end is not above
        their high end, resonances below 0.4 fs, a speed profile within its range, a
        fault that can be simulated as labelled and whose lines do not alias."""
        for rule in (self._bearings_problem, self._ranges_problem,
                     self._measurement_problem, self._speed_problem, self._fault_problem):
            problem = rule()
            if problem:
                return problem
        return None

    def _bearings_problem(self) -> str | None:
        for role in ("support", "intermediate"):
            name = getattr(self.bearings, role)
            if name not in self.catalog:
                return (f"bearings.{role} = {name!r}: expected one of the catalog: "
                        + ", ".join(self.catalog))
        return None

    def _ranges_problem(self) -> str | None:
        for section, low, high in RANGE_PAIRS:
            table = getattr(self, section)
            if getattr(table, low) > getattr(table, high):
                return (f"{section}.{low} = {getattr(table, low)!r}: expected at most "
                        f"{section}.{high} ({getattr(table, high)!r})")
        return None

    def _measurement_problem(self) -> str | None:
        """Resonances and impulses below 0.4 fs; a high-pass corner drawn above 0 Hz."""
        m, i, fs = self.measurement, self.interference, self.simulation.fs_hz
        internal = RESONANCE_MAX_FRACTION * self.simulation.internal_fs_hz
        if m.resonances > 0 and m.resonance_low_hz > internal:
            rate = ("simulation.fs_hz" if self.simulation.internal_factor == 1 else
                    f"the dynamics' rate ({self.simulation.internal_factor} x simulation.fs_hz)")
            return (f"measurement.resonance_low_hz = {m.resonance_low_hz!r}: expected at most "
                    f"0.4 x {rate} = {internal:g} Hz")
        top = RESONANCE_MAX_FRACTION * fs
        impacts = i.impulse_rate_hz > 0 or i.looseness_rel > 0 or i.distractor_rel > 0
        if impacts and i.impulse_low_hz > top:
            return (f"interference.impulse_low_hz = {i.impulse_low_hz!r}: expected at most "
                    f"0.4 x simulation.fs_hz = {top:g} Hz")
        if i.process_noise_rel > 0 and i.process_noise_low_hz > 0.225 * fs:
            return (f"interference.process_noise_low_hz = {i.process_noise_low_hz!r}: "
                    f"expected at most 0.225 x simulation.fs_hz = {0.225 * fs:g} Hz")
        if m.highpass_high_hz > 0 and m.highpass_low_hz <= 0:
            return (f"measurement.highpass_low_hz = {m.highpass_low_hz!r}: expected above 0 "
                    "when measurement.highpass_high_hz > 0 (the corner is drawn log-uniform)")
        if m.highpass_high_hz >= self.simulation.internal_fs_hz / 2:
            return (f"measurement.highpass_high_hz = {m.highpass_high_hz!r}: expected below "
                    "simulation.fs_hz / 2")
        return None

    def _speed_problem(self) -> str | None:
        return profile_of(self.speed).problem(self.speed, self.operating.hp_speed_hz)

    def _fault_problem(self) -> str | None:
        """A defect that can be (the fault kind's check) and whose lines do not alias
        at the record's top speed (faults.check_lines); a healthy scenario has none."""
        fault = self.fault
        if fault.healthy:
            return None
        bearing = self.bearing_at(fault.location)
        return (fault_kind(fault.type).check(fault, bearing)
                or check_lines(bearing, ring_orders(fault.location, self.operating.speed_ratio),
                               self.top_speed_hz(), self.simulation.fs_hz))


def _catalog(catalog: Any) -> dict[str, CatalogEntry]:
    if not isinstance(catalog, dict):
        raise ConfigError(f"catalog = {catalog!r}: expected a table of bearings")
    out = {}
    for name, entry in catalog.items():
        if not isinstance(entry, dict):
            raise ConfigError(f"catalog.{name} = {entry!r}: expected a table")
        checked = CatalogEntry(**check_table(f"catalog.{name}", entry, CATALOG_FIELDS))
        if checked.inner_race_diameter_mm >= checked.outer_race_diameter_mm:
            raise ConfigError(f"catalog.{name}.inner_race_diameter_mm = "
                              f"{checked.inner_race_diameter_mm!r}: expected less than "
                              f"outer_race_diameter_mm ({checked.outer_race_diameter_mm!r})")
        out[name] = checked
    return out


def field_at(dotted: str, where: str = "") -> Field:
    """The Field of a scenario key; ConfigError naming it (after ``where``) when the
    key is none."""
    field = field_of(dotted)
    if field is not None:
        return field
    raise ConfigError(f"{where + ': ' if where else ''}unknown scenario key {dotted!r}: "
                      "expected section.key of " + ", ".join(SCHEMA)
                      + " (or catalog.NAME.field)")


def checked_values(values: dict[str, Any]) -> dict[str, Any]:
    """Dotted keys to values, each value checked against its key.

    Parameters
    ----------
    values : dict
        Dotted scenario keys to values.

    Returns
    -------
    dict
        The same keys, each value coerced to its key's type (an integer to a float
        where the key is a number, a fault type's alias to its name).

    Raises
    ------
    ConfigError
        Naming the first unknown key or bad value.
    """
    return {key: check_value(key, value, field_at(key)) for key, value in values.items()}


def with_values(sections: dict[str, Any], values: dict[str, Any]) -> dict[str, Any]:
    """Scenario sections with dotted values set; a catalog entry changed is checked
    again, the rules across keys are not (``Scenario(**sections)`` checks them).

    Parameters
    ----------
    sections : dict
        Section name to section, as :meth:`Scenario.sections` gives them.
    values : dict
        Dotted keys to values as :func:`checked_values` gives them.

    Returns
    -------
    dict
        New sections; those no value touches are the same objects.
    """
    changes: dict[str, dict] = {}
    for dotted, value in values.items():
        section, _, name = dotted.partition(".")
        changes.setdefault(section, {})[name] = value
    out = dict(sections)
    for section, change in changes.items():
        if section != "catalog":
            out[section] = _replaced(out[section], change)
            continue
        catalog, entries = dict(out["catalog"]), {}
        for dotted, value in change.items():
            name, _, key = dotted.partition(".")
            entries.setdefault(name, asdict(catalog[name]) if name in catalog else {})[key] = value
        catalog.update(_catalog(entries))
        out["catalog"] = catalog
    return out


def _replaced(table: Any, change: dict[str, Any]) -> Any:
    """A section (a frozen dataclass of declared keys, no __post_init__) with some of
    its keys given checked values: dataclasses.replace without the call of __init__,
    which planning a sweep does thousands of times a second."""
    new = object.__new__(type(table))
    new.__dict__.update(table.__dict__)
    new.__dict__.update(change)
    return new


@functools.lru_cache(maxsize=4096)
def field_of(dotted: str) -> Field | None:
    """The Field of a scenario key (section.key or catalog.NAME.key), else None."""
    parts = dotted.split(".")
    if len(parts) == 2 and parts[0] in SCHEMA:
        return SCHEMA[parts[0]].get(parts[1])
    if len(parts) == 3 and parts[0] == "catalog":
        return CATALOG_FIELDS.get(parts[2])
    return None


__all__ = ["CATALOG_FIELDS", "RANGE_PAIRS", "SCHEMA", "SECTIONS", "CatalogEntry", "Scenario",
           "checked_values", "field_at", "field_of", "with_values"]
