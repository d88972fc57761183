"""The label table: one row per measured recording, in CSV or TOML, declared once.

Every key a row may hold is in ``ROW`` (scalars checked by :class:`datagen.config.Field`,
the compound ones by a parser of their own), every key of a bearing in ``BEARING``;
``ONE_OF`` lists the keys of which a row gives exactly one (or at most one).
``read_table(path)`` returns the validated :class:`Row` objects; a malformed table
raises :class:`TableError` naming the table, the row and the key, with what is allowed.

TOML: optional ``description`` and ``version`` strings, a ``[defaults]`` table of row
keys shared by every row, ``[machine.NAME]`` tables of row keys shared by the rows
whose machine_id is NAME (bearings, load, fs_hz, unit, channels...), and the rows as
``[[recording]]`` tables (a row's key replaces its machine's, which replaces the
default). CSV: a header of row keys, one line per recording, empty cells
for keys not given, lines starting with ``#`` ignored; its compound cells are written
``name=value; name=value`` (channels, bearings, e.g. ``drive_end:6205-2RS;
fan_end:n_balls=8,ball_diameter_mm=6.75,pitch_diameter_mm=28.5``) and ``t:hz; t:hz``
(speed_profile_hz). See the README for the meaning of every key.
"""
from __future__ import annotations

import csv
from dataclasses import dataclass, replace
from functools import lru_cache
import math
from pathlib import Path
import re
from typing import Any, Callable

from ..physics.bearings import Bearing, MachineBearing
from ..config import ConfigError, load_config, read_toml
from ..validation import PHASE_DEG, RATE_HZ, Field, check_value, unknown_key
from .formats import FORMATS, SUFFIXES
from ..dataset.schema import SPLITS
from ..physics.faults import FAULT_TYPES, HEALTHY, canonical_fault_type
from .errors import TableError

# The plausible speeds of a shaft: below, a reading error (0 rpm); above, rpm given as Hz.
MIN_SPEED_HZ, MAX_SPEED_HZ = 0.1, 2000.0
G = 9.80665                 # m/s^2 per g
MM_PER_INCH = 25.4
UNITS = ("m/s^2", "g", "mV", "V")     # mV and V with the sensor's sensitivity
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.\-]*$")
_CHANNEL = re.compile(r"^acc_[A-Za-z0-9_]+$")
_POSITION = re.compile(r"^[a-z][a-z0-9_]*$")


@dataclass(frozen=True)
class Column:
    """A row key: ``check(value, where)`` returns the checked value (``where`` names
    it in messages); ``default`` when the row leaves it out (None: no default)."""

    check: Callable[[Any, str], Any]
    default: Any = None
    doc: str = ""


def _scalar(field: Field) -> Callable[[Any, str], Any]:
    """A checker for one scalar: a CSV cell's text is read as the field's type first."""
    def check(value: Any, where: str) -> Any:
        if isinstance(value, str) and field.kind in (int, float):
            try:
                value = field.kind(value)
            except ValueError:
                raise TableError(f"{where} = {value!r}: expected {field.allowed()}") from None
        try:
            return check_value(where, value, field)
        except ConfigError as err:
            raise TableError(str(err)) from None
    return check


def _name(value: Any, where: str) -> str:
    if not isinstance(value, str) or not _NAME.match(value):
        raise TableError(f"{where} = {value!r}: expected a name of letters, digits and _.-")
    return value


def _text(value: Any, where: str) -> str:
    if not isinstance(value, str):
        raise TableError(f"{where} = {value!r}: expected a string")
    return value.strip()


def _pairs(value: Any, where: str, sep: str) -> list[tuple[str, str]]:
    """``a<sep>b; c<sep>d`` (CSV) as [(a, b), (c, d)]."""
    items = [item.strip() for item in value.split(";") if item.strip()]
    out = []
    for item in items:
        key, found, rest = item.partition(sep)
        if not found or not key.strip():
            raise TableError(f"{where}: {item!r}: expected NAME{sep}VALUE entries separated by ;")
        out.append((key.strip(), rest.strip()))
    return out


def _mapping(value: Any, where: str, sep: str) -> dict:
    """A TOML table, or a CSV cell of ``name<sep>value`` entries."""
    if isinstance(value, str):
        items = _pairs(value, where, sep)
        if len({k for k, _ in items}) != len(items):
            raise TableError(f"{where} = {value!r}: a name given twice")
        value = dict(items)
    if not isinstance(value, dict) or not value:
        raise TableError(f"{where} = {value!r}: expected a non-empty table of names")
    return value


def _channels(value: Any, where: str) -> dict[str, str]:
    """{channel: source in the file}: a variable or column name, a pattern with * and ?,
    either with an optional [index] of the channel in a 2-D array (``[1]`` alone for a
    WAV channel or a column of a table without a header)."""
    out = {}
    for name, source in _mapping(value, where, "=").items():
        if not _CHANNEL.match(name):
            raise TableError(f"{where}: channel {name!r}: expected acc_ and letters, digits or _")
        out[name] = _text(source, f"{where}.{name}")
    return out


def _profile(value: Any, where: str) -> tuple[tuple[float, float], ...]:
    """(time_s, speed_hz) points of a speed profile, times increasing."""
    if isinstance(value, str):
        value = _pairs(value, where, ":")
    try:
        points = tuple((float(t), float(f)) for t, f in value)
    except (TypeError, ValueError):
        raise TableError(f"{where} = {value!r}: expected time_s:speed_hz points, e.g. "
                         "'0:10; 5:30'") from None
    times = [t for t, _ in points]
    if len(points) < 2 or any(b <= a for a, b in zip(times, times[1:])) \
            or not all(math.isfinite(t) for t in times):
        raise TableError(f"{where}: expected two or more points with increasing times")
    for _, f in points:
        if not (MIN_SPEED_HZ <= f <= MAX_SPEED_HZ):
            raise TableError(f"{where}: speed {f!r} Hz: expected a number in "
                             f"[{MIN_SPEED_HZ:g}, {MAX_SPEED_HZ:g}]")
    return points


BEARING: dict[str, Column] = {
    "model": Column(_name, None, "a catalog name (its seal suffix may be left out), or the "
                                 "name of this geometry"),
    "n_balls": Column(_scalar(Field(int, 3, 200)), None, "number of rolling elements"),
    "ball_diameter_mm": Column(_scalar(Field(float, 0.1, 1000.0)), None, "of a rolling element"),
    "ball_diameter_in": Column(_scalar(Field(float, 0.1 / MM_PER_INCH, 1000.0 / MM_PER_INCH)),
                               None, "the same in inches"),
    "pitch_diameter_mm": Column(_scalar(Field(float, 0.5, 10000.0)), None,
                                "of the circle of their centres"),
    "pitch_diameter_in": Column(_scalar(Field(float, 0.5 / MM_PER_INCH, 10000.0 / MM_PER_INCH)),
                                None, "the same in inches"),
    "contact_angle_deg": Column(_scalar(Field(float, 0.0, 80.0)), 0.0, "0: deep groove"),
    "rotating_ring": Column(_scalar(Field(str, choices=("inner", "outer"))), "inner",
                            "the ring that turns with the shaft; the other stands still"),
}
GEOMETRY = ("n_balls", "ball_diameter_mm", "pitch_diameter_mm")
INCHES = {"ball_diameter_in": "ball_diameter_mm", "pitch_diameter_in": "pitch_diameter_mm"}


@dataclass(frozen=True)
class BearingSpec:
    """A bearing position of a machine: where it is, the bearing, the turning ring."""

    position: str
    bearing: Bearing
    rotating_ring: str

    @property
    def ring_orders(self) -> tuple[float, float]:
        """(inner, outer) ring speeds as orders of the shaft whose speed a row gives."""
        return (1.0, 0.0) if self.rotating_ring == "inner" else (0.0, 1.0)

    def machine_bearing(self) -> MachineBearing:
        """The entry of the records' ``machine_bearings``."""
        return MachineBearing.of(self.position, self.bearing, *self.ring_orders)


@lru_cache(maxsize=1)
def _catalog() -> dict:
    """The packaged bearing catalog (read once)."""
    return load_config().catalog


def _bearing(position: str, value: Any, where: str) -> BearingSpec:
    if isinstance(value, str):
        value = ({"model": value} if "=" not in value
                 else dict(_pairs(value.replace(",", ";"), where, "=")))
    if not isinstance(value, dict):
        raise TableError(f"{where} = {value!r}: expected a catalog name or a geometry")
    unknown = [k for k in value if k not in BEARING]
    if unknown:
        raise TableError(f"{where}: " + unknown_key(repr(unknown[0]), BEARING))
    got = {k: BEARING[k].check(v, f"{where}.{k}") for k, v in value.items()}
    for inches, mm in INCHES.items():
        if inches in got:
            if mm in got:
                raise TableError(f"{where}: give {mm} or {inches}, not both")
            got[mm] = got.pop(inches) * MM_PER_INCH
    spec = {k: got.get(k, column.default) for k, column in BEARING.items()}
    angle = math.radians(spec["contact_angle_deg"])
    given = [k for k in GEOMETRY if k in got]
    if given:
        missing = [k for k in GEOMETRY if k not in got]
        if missing:
            raise TableError(f"{where}: missing {missing[0]} (a geometry gives "
                             + ", ".join(GEOMETRY) + ")")
        ball, pitch = spec["ball_diameter_mm"], spec["pitch_diameter_mm"]
        if ball >= pitch:
            raise TableError(f"{where}: ball_diameter_mm = {ball:g}: expected less than "
                             f"pitch_diameter_mm = {pitch:g}")
        name = spec["model"] or f"{spec['n_balls']}x{ball:g}/{pitch:g}mm"
        bearing = Bearing.from_geometry(name, spec["n_balls"], ball * 1e-3, pitch * 1e-3, angle)
    else:
        catalog = _catalog()
        model = _catalog_name(spec["model"], catalog, where)
        bearing = catalog[model].bearing(model)
        if angle:
            bearing = replace(bearing, contact_angle_rad=angle)
    return BearingSpec(position, bearing, spec["rotating_ring"])


def _catalog_name(model: str | None, catalog: dict, where: str) -> str:
    """The catalog's name of ``model``: itself, or the one entry that is ``model`` and a
    seal suffix (``6205`` for ``6205-2RS``)."""
    if model in catalog:
        return model
    sealed = [name for name in catalog if model and name.startswith(model + "-")]
    if len(sealed) == 1:
        return sealed[0]
    raise TableError(f"{where}: unknown bearing {model!r}: expected a geometry ("
                     + ", ".join(GEOMETRY) + ") or one of the catalog: " + ", ".join(catalog))


def _bearings(value: Any, where: str) -> tuple[BearingSpec, ...]:
    """Every bearing position of the machine: {position: catalog name or geometry}."""
    out = []
    for position, spec in _mapping(value, where, ":").items():
        if not _POSITION.match(position):
            raise TableError(f"{where}: position {position!r}: expected lower-case letters, "
                             "digits and _")
        out.append(_bearing(position, spec, f"{where}.{position}"))
    return tuple(out)


ROW: dict[str, Column] = {
    "file": Column(_text, None, "the recording's file, relative to the table's folder"),
    "format": Column(_scalar(Field(str, choices=tuple(FORMATS))), None,
                     "the file's format where its suffix does not say it"),
    "recording_id": Column(_name, None, "unique; default: the file's stem, or its path in the "
                                        "table's folder where two stems are alike"),
    "machine_id": Column(_name, "measured", "the machine or rig"),
    "load": Column(_text, "", "the load it ran under, as its source names it"),
    "split": Column(_scalar(Field(str, choices=SPLITS)), "test", "every record of the row's"),
    "fault_type": Column(_scalar(Field(str, choices=FAULT_TYPES, canonical=canonical_fault_type)),
                         None, "the simulator's vocabulary (none, ball read too)"),
    "fault_location": Column(_name, None, "a bearing position; default: the first"),
    "fault_width_mm": Column(_scalar(Field(float, 0.0, 1000.0)), None,
                             "the defect's size; 0 for normal, else unknown (NaN) by default"),
    "fault_width_in": Column(_scalar(Field(float, 0.0, 40.0)), None, "the same in inches"),
    "fault_arc_deg": Column(_scalar(Field(float, 0.0, 360.0)), None,
                            "the same as an arc of the faulted raceway (inner or outer)"),
    "fault_depth_mm": Column(_scalar(Field(float, 0.0, 1000.0)), None, "as fault_width_mm"),
    "fault_phase_deg": Column(_scalar(Field(float, *PHASE_DEG)), math.nan,
                              "the defect's angle, counterclockwise from 3 o'clock"),
    "bearings": Column(_bearings, None, "{position: catalog name or geometry}"),
    "channels": Column(_channels, None, "{acc_NAME: variable, column or [index]}"),
    "fs_hz": Column(_scalar(Field(float, *RATE_HZ)), None, "sampling rate"),
    "fs_from": Column(_text, None, "the variable or column holding the sampling rate"),
    "unit": Column(_scalar(Field(str, choices=UNITS)), None, "of the file's values; default m/s^2"),
    "sensitivity_mv_per_g": Column(_scalar(Field(float, 1e-6, 1e6)), None, "for mV and V"),
    "scale_to_m_per_s2": Column(_scalar(Field(float, 1e-12, 1e12)), None,
                                "a factor instead of a unit (WAV: m/s^2 at full scale)"),
    "speed_hz": Column(_scalar(Field(float, MIN_SPEED_HZ, MAX_SPEED_HZ)), None,
                       "a constant shaft speed"),
    "speed_rpm": Column(_scalar(Field(float, 60 * MIN_SPEED_HZ, 60 * MAX_SPEED_HZ)), None,
                        "the same in rpm"),
    "speed_from": Column(_text, None, "a variable or column of the speed (one value or "
                                      "one per sample)"),
    "speed_unit": Column(_scalar(Field(str, choices=("hz", "rpm"))), None, "of speed_from"),
    "tacho_from": Column(_text, None, "a variable or column of tachometer pulses"),
    "pulses_per_rev": Column(_scalar(Field(int, 1, 10000)), 1, "of tacho_from"),
    "speed_profile_hz": Column(_profile, None, "time_s:speed_hz points"),
    "record_s": Column(_scalar(Field(float, 1e-4, 1e5)), None, "cut into records this long"),
    "record_samples": Column(_scalar(Field(int, 16, 10 ** 10)), None, "the same in samples"),
    "note": Column(_text, None, "free text, kept in the manifest"),
}
# (keys, required): exactly one of the keys (required) or at most one.
ONE_OF = (
    (("fs_hz", "fs_from"), False),      # a WAV file holds its rate; others need one
    (("speed_hz", "speed_rpm", "speed_from", "tacho_from", "speed_profile_hz"), True),
    (("unit", "scale_to_m_per_s2"), False),
    (("fault_width_mm", "fault_width_in", "fault_arc_deg"), False),
    (("record_s", "record_samples"), False),
)
# key: the key it goes with.
NEEDS = {"speed_unit": "speed_from", "pulses_per_rev": "tacho_from"}
REQUIRED = ("file", "fault_type", "bearings", "channels")
TOP_LEVEL = ("description", "version", "defaults", "machine", "recording")
# Row keys a [machine.NAME] table may not hold: those of one recording, and its name.
NOT_MACHINE_KEYS = ("file", "recording_id", "machine_id", "note")


@dataclass(frozen=True)
class Row:
    """A validated row: ``values`` holds every key of ROW (None: not given), ``file``
    resolved against the table's folder; ``relative``: the file as the row gives it,
    relative to that folder (its name where the row gives an absolute path)."""

    table: str
    index: int
    values: dict
    relative: str = ""

    def __getitem__(self, key: str) -> Any:
        return self.values[key]

    @property
    def where(self) -> str:
        """How messages name the row: table, row number and recording id."""
        return f"{self.table} row {self.index} ({self.values['recording_id']})"

    @property
    def scale_to_m_per_s2(self) -> float:
        """The factor from the file's values to m/s^2."""
        if self["scale_to_m_per_s2"] is not None:
            return self["scale_to_m_per_s2"]
        unit = self["unit"] or "m/s^2"
        if unit in ("mV", "V"):
            return (1.0 if unit == "mV" else 1000.0) / self["sensitivity_mv_per_g"] * G
        return G if unit == "g" else 1.0

    @property
    def bearing_at_fault(self) -> BearingSpec:
        return next(b for b in self["bearings"] if b.position == self["fault_location"])


def check_row(raw: dict, table: str, index: int, root: Path,
              default_id: str | None = None) -> Row:
    """Validate one row (defaults merged in); file paths resolved against ``root``;
    ``default_id``: the recording_id where the row gives none (None: the file's stem)."""
    where = f"{table} row {index}"
    unknown = [k for k in raw if k not in ROW]
    if unknown:
        raise TableError(f"{where}: " + unknown_key(repr(unknown[0]), ROW))
    given = {k: v for k, v in raw.items() if v is not None and v != ""}
    for key in REQUIRED:
        if key not in given:
            raise TableError(f"{where}: missing {key}")
    values = {k: column.default for k, column in ROW.items()}
    values.update({k: ROW[k].check(v, f"{where} {k}") for k, v in given.items()})
    for keys, required in ONE_OF:
        present = [k for k in keys if k in given]
        if len(present) > 1 or (required and not present):
            raise TableError(f"{where}: expected " + ("exactly" if required else "at most")
                             + " one of " + ", ".join(keys)
                             + (f" (got {', '.join(present)})" if present else ""))
    for key, other in NEEDS.items():
        if key in given and other not in given:
            raise TableError(f"{where}: {key} goes with {other}")
    if "speed_from" in given and "speed_unit" not in given:
        raise TableError(f"{where}: speed_from needs speed_unit (hz or rpm)")
    unit = values["unit"]
    if (unit in ("mV", "V")) != ("sensitivity_mv_per_g" in given):
        raise TableError(f"{where}: sensitivity_mv_per_g goes with unit mV or V, and they need it")
    given = Path(values["file"])
    relative = given.name if given.is_absolute() or ".." in given.parts else given.as_posix()
    values["file"] = str(root / values["file"])
    values["recording_id"] = values["recording_id"] or _name(
        default_id or given.stem, f"{where} recording_id (from the file's "
                                  + ("path)" if default_id else "stem)"))
    values["format"] = values["format"] or _format(values["file"], where)
    _check_fault(values, where)
    return Row(table, index, values, relative)


def path_id(file: str) -> str:
    """A recording id from a file's path in the table's folder: its folders and stem
    joined by ``-`` (``a/b/run.mat``: ``a-b-run``)."""
    path = Path(file)
    return "-".join([*path.parent.parts, path.stem]) if path.parent.parts else path.stem


def _format(file: str, where: str) -> str:
    suffix = Path(file).suffix.lower()
    if suffix not in SUFFIXES:
        raise TableError(f"{where}: file {Path(file).name!r}: no known suffix ("
                         + ", ".join(SUFFIXES) + "); give format (one of "
                         + ", ".join(FORMATS) + ")")
    return SUFFIXES[suffix]


def _check_fault(values: dict, where: str) -> None:
    """The fault location (default the first bearing), its size (0 for normal)."""
    positions = [b.position for b in values["bearings"]]
    location = values["fault_location"] or positions[0]
    if location not in positions:
        raise TableError(f"{where} fault_location = {location!r}: expected one of the "
                         "bearings: " + ", ".join(positions))
    values["fault_location"] = location
    if values["fault_width_in"] is not None:
        values["fault_width_mm"] = values["fault_width_in"] * MM_PER_INCH
    if values["fault_arc_deg"] is not None:
        values["fault_width_mm"] = _arc_mm(values, location, where)
    del values["fault_width_in"], values["fault_arc_deg"]
    normal = values["fault_type"] == HEALTHY
    for key in ("fault_width_mm", "fault_depth_mm"):
        if values[key] is None:
            values[key] = 0.0 if normal else math.nan
        elif normal and values[key] != 0:
            raise TableError(f"{where} {key} = {values[key]!r}: a normal recording has no "
                             "defect (0 or left out)")


RACEWAYS = {"outer": 0, "inner": 1}       # index into Bearing.contact_diameters_m


def _arc_mm(values: dict, location: str, where: str) -> float:
    """A fault_arc_deg as a width in mm along the faulted raceway: arc / 360 x pi x the
    diameter the balls roll on (D_p +- d cos alpha, Bearing.contact_diameters_m)."""
    arc, kind = values["fault_arc_deg"], values["fault_type"]
    if kind == HEALTHY:
        return arc          # 0, or refused below as a defect of a normal recording
    if kind not in RACEWAYS:
        raise TableError(f"{where} fault_arc_deg = {arc!r}: an arc of a raceway, and a "
                         f"{kind} fault lies on none (give fault_width_mm)")
    bearing = next(b for b in values["bearings"] if b.position == location).bearing
    diameter_m = bearing.contact_diameters_m[RACEWAYS[kind]]
    return arc / 360.0 * math.pi * diameter_m * 1e3


def raw_rows(path: Path) -> tuple[list[dict], dict]:
    """The rows of a label table as given (defaults merged in), and its top level
    (TOML: description, version)."""
    if not path.is_file():
        raise TableError(f"{path}: no such label table")
    if path.suffix.lower() == ".toml":
        try:
            tree = read_toml(path)
        except ConfigError as err:
            raise TableError(str(err)) from None
        return _toml_rows(path, tree), tree
    if path.suffix.lower() in (".csv", ".tsv"):
        return _csv_rows(path), {}
    raise TableError(f"{path}: a label table is a .csv or .toml file")


def _toml_rows(path: Path, tree: dict) -> list[dict]:
    unknown = [k for k in tree if k not in TOP_LEVEL]
    if unknown:
        raise TableError(f"{path.name}: " + unknown_key(repr(unknown[0]), TOP_LEVEL))
    defaults, rows = tree.get("defaults", {}), tree.get("recording")
    if not isinstance(defaults, dict):
        raise TableError(f"{path.name}: defaults: expected a table of row keys")
    if not isinstance(rows, list) or not rows or not all(isinstance(r, dict) for r in rows):
        raise TableError(f"{path.name}: expected one or more [[recording]] tables")
    machines = _machines(path, tree.get("machine", {}))
    given = sorted({key for table in machines.values() for key in table})
    out = []
    for number, row in enumerate(rows, start=1):
        name = row.get("machine_id", defaults.get("machine_id"))
        lacking = [key for key in given if key not in row and key not in defaults]
        if machines and name not in machines and lacking:
            named = "no machine_id" if name is None else f"machine_id {name!r}"
            raise TableError(f"{path.name} row {number}: {named} names no [machine.NAME] "
                             "table: expected one of " + ", ".join(machines)
                             + f" (or {lacking[0]} in the row)")
        out.append(merge_defaults(merge_defaults(defaults, machines.get(name, {})), row))
    return out


def unused_machines(tree: dict) -> list[str]:
    """A warning for each [machine.NAME] table of a TOML label table (its top level)
    that no row's machine_id (or the defaults') names: legal, but its keys reach no
    recording."""
    defaults, rows = tree.get("defaults", {}), tree.get("recording", [])
    named = {row.get("machine_id", defaults.get("machine_id")) for row in rows}
    return [f"[machine.{name}]: no recording has machine_id {name!r}, so its keys are "
            "not used" for name in tree.get("machine", {}) if name not in named]


def _machines(path: Path, tables: Any) -> dict[str, dict]:
    """The [machine.NAME] tables: NAME -> its row keys."""
    if not isinstance(tables, dict) or not all(isinstance(t, dict) for t in tables.values()):
        raise TableError(f"{path.name}: machine: expected [machine.NAME] tables of row keys")
    for name, table in tables.items():
        for key in table:
            if key not in ROW or key in NOT_MACHINE_KEYS:
                allowed = [k for k in ROW if k not in NOT_MACHINE_KEYS]
                raise TableError(f"{path.name} [machine.{name}]: "
                                 + (f"{key} belongs to a recording: expected one of "
                                    + ", ".join(allowed) if key in ROW
                                    else unknown_key(repr(key), allowed)))
    return tables


def merge_defaults(defaults: dict, row: dict) -> dict:
    """A row on top of the defaults: its keys replace theirs, and a key of a ONE_OF
    group replaces the defaults' keys of that group (speed_rpm in a row, speed_hz in
    the defaults: the row's speed)."""
    replaced = {key for keys, _ in ONE_OF if any(k in row for k in keys) for key in keys}
    return {**{k: v for k, v in defaults.items() if k not in replaced}, **row}


def _csv_rows(path: Path) -> list[dict]:
    try:
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError:
        raise TableError(f"{path.name}: not UTF-8 text, so not a CSV table") from None
    lines = [line for line in text.splitlines() if line.strip() and not line.lstrip().startswith("#")]
    delimiter = "\t" if path.suffix.lower() == ".tsv" else ","
    try:
        rows = list(csv.reader(lines, delimiter=delimiter, strict=True))
    except csv.Error as err:
        raise TableError(f"{path.name}: not a valid CSV table ({err})") from None
    if len(rows) < 2:
        raise TableError(f"{path.name}: expected a header line and one or more rows")
    header = [h.strip() for h in rows[0]]
    if len(set(header)) != len(header):
        raise TableError(f"{path.name}: a column named twice in the header")
    out = []
    for number, cells in enumerate(rows[1:], start=1):
        if len(cells) != len(header):
            raise TableError(f"{path.name} row {number}: {len(cells)} cells, the header has "
                             f"{len(header)}")
        out.append({h: c.strip() for h, c in zip(header, cells)})
    return out


def check_rows(raws: list[dict], table: str, root: Path) -> list[Row]:
    """Validate rows; recording ids unique, one set of bearings per machine."""
    stems = [Path(str(raw.get("file") or "")).stem for raw in raws]
    defaulted = [stem if not raw.get("recording_id") else None
                 for raw, stem in zip(raws, stems)]
    alike = {stem for stem in defaulted if stem and defaulted.count(stem) > 1}
    rows = [check_row(raw, table, i, root,
                      path_id(str(raw.get("file"))) if stem in alike else None)
            for i, (raw, stem) in enumerate(zip(raws, defaulted), start=1)]
    seen, machines = {}, {}
    for row in rows:
        first = seen.setdefault(row["recording_id"], row.index)
        if first != row.index:
            raise TableError(f"{row.where}: recording_id also in row {first}; set "
                             "recording_id to tell them apart")
        machine = tuple(b.machine_bearing() for b in row["bearings"])
        bearings = machines.setdefault(row["machine_id"], (row.index, machine))
        if bearings[1] != machine:
            raise TableError(f"{row.where}: machine {row['machine_id']!r} has other bearings "
                             f"in row {bearings[0]}; one machine, one set of bearings")
    return rows


def read_table(path: str | Path, root: str | Path | None = None) -> list[Row]:
    """The validated rows of a label table; files relative to ``root`` (default: the
    table's folder)."""
    path = Path(path)
    raws, _ = raw_rows(path)
    return check_rows(raws, path.name, Path(root) if root is not None else path.parent)


__all__ = ["BEARING", "BearingSpec", "Column", "MAX_SPEED_HZ", "MIN_SPEED_HZ", "ONE_OF", "ROW",
           "Row", "TableError", "check_row", "check_rows", "raw_rows", "read_table",
           "unused_machines"]
