"""Import of the CWRU Bearing Data Center's original MATLAB files.

``read_cwru_mat(path)`` reads one file into a :class:`CwruRecording` (channels in
m/s^2, the test's labels from the file-number table); ``import_cwru(paths, out)``
writes a set of them in the dataset layout (one record per file, split "test").

The file number comes from the file name: leading digits (``105.mat``,
``105_IR007_0HP_12kDE.mat``) or, for the mirrors' names, trailing ones
(``12k_Drive_End_IR007_0_105.mat``, ``normal_0_97.mat``).
"""
from __future__ import annotations

from dataclasses import dataclass
import math
from pathlib import Path
import re
from typing import Iterable

import numpy as np
import scipy.io
from scipy.io.matlab import MatReadError

from .bearings import Bearing, MachineBearing, characteristic_frequencies
from .config import load_config
from .dataset import DatasetError, sha256_file, write_records

G = 9.80665                 # m/s^2 per g: the files hold accelerations in g
MM_PER_INCH = 25.4
TABLE_VERSION = "cwru-files-1"
# The motor's nominal speed at each load (hp), used when a file stores no RPM.
NOMINAL_RPM = {0: 1797.0, 1: 1772.0, 2: 1750.0, 3: 1730.0}
DRIVE_END_BEARING = "6205-2RS"      # from the packaged catalog
FAN_END_BEARING = "6203-2RS"        # from the packaged catalog
SENSORS = ("DE", "FE", "BA")        # drive end, fan end, base; channel acc_<sensor>
LOCATIONS = {"DE": "drive_end", "FE": "fan_end"}


class CwruError(DatasetError):
    """A CWRU file that cannot be imported, described in one line naming it."""


@dataclass(frozen=True)
class CwruFile:
    """One row of the file-number table.

    fault_type: normal|inner|outer|rolling_element; diameter_in: defect diameter
    (in, 0 for normal); load_hp: motor load; fs: sampling rate (Hz); sensor: "DE"
    or "FE", the faulted bearing (drive end for normal); clock: outer-race defect
    position (3, 6 or 12 o'clock), None otherwise.
    """

    number: int
    fault_type: str
    diameter_in: float
    load_hp: int
    fs: float
    sensor: str
    clock: int | None = None

    @property
    def diameter_mm(self) -> float:
        return self.diameter_in * MM_PER_INCH

    @property
    def nominal_rpm(self) -> float:
        return NOMINAL_RPM[self.load_hp]

    @property
    def location(self) -> str:
        return LOCATIONS[self.sensor]

    @property
    def bearing_model(self) -> str:
        return DRIVE_END_BEARING if self.sensor == "DE" else FAN_END_BEARING

    @property
    def phase_deg(self) -> float:
        """The outer-race defect's angle in MODEL.md's frame (counterclockwise from
        3 o'clock: 3 -> 0, 6 -> -90, the bottom; 12 -> 90); NaN for other faults."""
        if self.clock is None:
            return math.nan
        return (90.0 - 30.0 * self.clock + 180.0) % 360.0 - 180.0


def _series(fs: float, sensor: str, rows: dict) -> dict[int, CwruFile]:
    """Table rows from {(fault_type, diameter_in, clock): (file at 0, 1, 2, 3 hp)};
    None where the data center has no file for that load."""
    table = {}
    for (fault, diameter, clock), numbers in rows.items():
        for load, number in enumerate(numbers):
            if number is not None:
                table[number] = CwruFile(number, fault, diameter, load, fs, sensor, clock)
    return table


# The file numbers of the CWRU Bearing Data Center, per set and motor load 0-3 hp.
# Confirmed against the `cwru` package's metadata (Litchiware/cwru, which lists
# every file of the four sets with its rpm, i.e. its load) and cross-checked with
# the file names of the mirror yyxyz/CaseWesternReserveUniversityData (12k drive
# end, 12k fan end, parts of 48k: "<set>_<fault><diameter>[@clock]_<load>_<number>")
# and of other public loaders. Included: normal baseline 97-100, 12k drive end
# (0.007-0.021 in, 0.028 in inner and ball), 48k drive end (0.007-0.021 in),
# 12k fan end. Not included: the 0.028 in outer-race and 0.040 in files, and the
# 48k normal set, which these sources do not confirm.
_IR, _B, _OR = "inner", "rolling_element", "outer"
FILES: dict[int, CwruFile] = {
    **_series(48000.0, "DE", {("normal", 0.0, None): (97, 98, 99, 100)}),
    **_series(12000.0, "DE", {
        (_IR, 0.007, None): (105, 106, 107, 108),
        (_B, 0.007, None): (118, 119, 120, 121),
        (_OR, 0.007, 6): (130, 131, 132, 133),
        (_OR, 0.007, 3): (144, 145, 146, 147),
        (_OR, 0.007, 12): (156, 158, 159, 160),
        (_IR, 0.014, None): (169, 170, 171, 172),
        (_B, 0.014, None): (185, 186, 187, 188),
        (_OR, 0.014, 6): (197, 198, 199, 200),
        (_IR, 0.021, None): (209, 210, 211, 212),
        (_B, 0.021, None): (222, 223, 224, 225),
        (_OR, 0.021, 6): (234, 235, 236, 237),
        (_OR, 0.021, 3): (246, 247, 248, 249),
        (_OR, 0.021, 12): (258, 259, 260, 261),
        (_IR, 0.028, None): (3001, 3002, 3003, 3004),
        (_B, 0.028, None): (3005, 3006, 3007, 3008),
    }),
    **_series(48000.0, "DE", {
        (_IR, 0.007, None): (109, 110, 111, 112),
        (_B, 0.007, None): (122, 123, 124, 125),
        (_OR, 0.007, 6): (135, 136, 137, 138),
        (_OR, 0.007, 3): (148, 149, 150, 151),
        (_OR, 0.007, 12): (161, 162, 163, 164),
        (_IR, 0.014, None): (174, 175, 176, 177),
        (_B, 0.014, None): (189, 190, 191, 192),
        (_OR, 0.014, 6): (201, 202, 203, 204),
        (_IR, 0.021, None): (213, 214, 215, 217),
        (_B, 0.021, None): (226, 227, 228, 229),
        (_OR, 0.021, 6): (238, 239, 240, 241),
        (_OR, 0.021, 3): (250, 251, 252, 253),
        (_OR, 0.021, 12): (262, 263, 264, 265),
    }),
    **_series(12000.0, "FE", {
        (_IR, 0.007, None): (278, 279, 280, 281),
        (_B, 0.007, None): (282, 283, 284, 285),
        (_OR, 0.007, 6): (294, 295, 296, 297),
        (_OR, 0.007, 3): (298, 299, 300, 301),
        (_OR, 0.007, 12): (302, 305, 306, 307),
        (_IR, 0.014, None): (274, 275, 276, 277),
        (_B, 0.014, None): (286, 287, 288, 289),
        (_OR, 0.014, 3): (310, 309, 311, 312),
        (_OR, 0.014, 6): (313, None, None, None),
        (_IR, 0.021, None): (270, 271, 272, 273),
        (_B, 0.021, None): (290, 291, 292, 293),
        (_OR, 0.021, 6): (315, None, None, None),
        (_OR, 0.021, 3): (None, 316, 317, 318),
    }),
}

_LEADING = re.compile(r"^(\d+)(?=[_.\-]|$)")
_TRAILING = re.compile(r"_(\d+)$")
_SIGNAL = re.compile(r"^X(\d+)_(DE|FE|BA)_time$")
_RPM = re.compile(r"^X(\d+)RPM$")


@dataclass(frozen=True)
class CwruRecording:
    """One file read: its table row, channels acc_DE/acc_FE/acc_BA (those present,
    float64, m/s^2), the shaft speed (rpm) and where it came from ("file" or
    "nominal": the file stores none), and the number of the variables used
    (differs from the file's own where a file holds only another number's set)."""

    path: Path
    info: CwruFile
    channels: dict[str, np.ndarray]
    rpm: float
    rpm_source: str
    variable_number: int

    @property
    def n_samples(self) -> int:
        return len(self.channels["acc_DE"])


def file_number(path: str | Path) -> int:
    """The CWRU file number in a file name (leading digits, else trailing ``_NNN``)."""
    stem = Path(path).stem
    match = _LEADING.match(stem) or _TRAILING.search(stem)
    if match is None:
        raise CwruError(f"{path}: no CWRU file number in the name (expected e.g. 105.mat "
                        "or 105_IR007_0HP_12kDE.mat)")
    return int(match.group(1))


def table_entry(path: str | Path) -> CwruFile:
    """The table row for a file, by the number in its name."""
    number = file_number(path)
    if number not in FILES:
        raise CwruError(f"{path}: file number {number} is not in the CWRU table "
                        f"({TABLE_VERSION}, {len(FILES)} files)")
    return FILES[number]


def _check_exists(path: Path) -> None:
    if not path.exists():
        raise CwruError(f"{path}: no such file")
    if not path.is_file():
        raise CwruError(f"{path}: not a file")


def _load_mat(path: Path) -> dict:
    try:
        return scipy.io.loadmat(str(path))
    except (MatReadError, ValueError, TypeError, OSError, NotImplementedError) as err:
        raise CwruError(f"{path}: not a readable MATLAB file ({err})") from None


def _variable_sets(mat: dict) -> dict[int, dict[str, str]]:
    """{number: {"DE"|"FE"|"BA"|"RPM": variable name}} of the file's variables."""
    sets: dict[int, dict[str, str]] = {}
    for name in mat:
        signal, rpm = _SIGNAL.match(name), _RPM.match(name)
        if signal:
            sets.setdefault(int(signal.group(1)), {})[signal.group(2)] = name
        elif rpm:
            sets.setdefault(int(rpm.group(1)), {})["RPM"] = name
    return sets


def _choose_set(path: Path, number: int, sets: dict) -> int:
    """The file's own variable number when present, else the single set it holds."""
    if number in sets:
        return number
    if len(sets) == 1:
        return next(iter(sets))
    found = ", ".join(f"X{n:03d}" for n in sorted(sets)) or "none"
    raise CwruError(f"{path}: no X{number:03d}_* variables, and not a single other set "
                    f"to fall back on (found: {found})")


def _signal(path: Path, name: str, value) -> np.ndarray:
    array = np.asarray(value)
    if (array.ndim != 2 or min(array.shape) != 1 or not np.issubdtype(array.dtype, np.number)
            or np.iscomplexobj(array)):
        raise CwruError(f"{path}: {name} is not a real numeric vector (shape {array.shape}, "
                        f"{array.dtype})")
    signal = array.astype(np.float64).ravel() * G
    bad = np.count_nonzero(~np.isfinite(signal))
    if bad:
        raise CwruError(f"{path}: {name} holds {bad} NaN or infinite sample(s)")
    return signal


def _rpm(path: Path, mat: dict, names: dict, info: CwruFile) -> tuple[float, str]:
    if "RPM" not in names:
        return info.nominal_rpm, "nominal"
    values = np.asarray(mat[names["RPM"]]).ravel()
    if values.dtype.kind not in "iuf":
        raise CwruError(f"{path}: {names['RPM']} holds {values.dtype} values, not a speed")
    if values.size != 1 or not math.isfinite(values[0]) or values[0] <= 0:
        raise CwruError(f"{path}: {names['RPM']} = {values.tolist()}: expected one speed > 0")
    return float(values[0]), "file"


def read_cwru_mat(path: str | Path) -> CwruRecording:
    """Read one CWRU .mat file: its signals (g converted to m/s^2) and shaft speed."""
    path = Path(path)
    _check_exists(path)
    info = table_entry(path)
    mat = _load_mat(path)
    sets = _variable_sets(mat)
    number = _choose_set(path, info.number, sets)
    names = sets[number]
    if "DE" not in names:
        raise CwruError(f"{path}: no drive-end signal X{number:03d}_DE_time")
    channels = {f"acc_{s}": _signal(path, names[s], mat[names[s]]) for s in SENSORS if s in names}
    lengths = {name: len(x) for name, x in channels.items()}
    if len(set(lengths.values())) > 1:
        raise CwruError(f"{path}: channels of different lengths {lengths}")
    rpm, source = _rpm(path, mat, names, info)
    return CwruRecording(path=path, info=info, channels=channels, rpm=rpm,
                         rpm_source=source, variable_number=number)


def bearing_at(sensor: str) -> Bearing:
    """The bearing at a sensor's end ("DE" or "FE") from the packaged catalog:
    6205-2RS at the drive end, 6203-2RS at the fan end."""
    name = FAN_END_BEARING if sensor == "FE" else DRIVE_END_BEARING
    return Bearing.from_catalog(name, load_config()["catalog"][name])


def cwru_record(recording: CwruRecording, channels: list[str]) -> dict:
    """A record dict of the dataset schema for one file, with these channels."""
    info = recording.info
    shaft_hz = recording.rpm / 60.0
    freqs = characteristic_frequencies(bearing_at(info.sensor), shaft_hz, 0.0)
    normal = info.fault_type == "normal"
    record = {
        "record_id": f"cwru-{info.number}", "run_id": f"cwru-{info.number}", "split": "test",
        "machine_id": "cwru", "load": f"{info.load_hp} hp", "tacho_hz": None,
        "fault_type": info.fault_type, "fault_location": info.location,
        "bearing_model": info.bearing_model, "fs": info.fs, "n_samples": recording.n_samples,
        "hp_speed_hz": shaft_hz, "lp_speed_hz": math.nan,
        "fault_width_mm": info.diameter_mm,
        "fault_depth_mm": 0.0 if normal else math.nan,   # EDM depth not confirmed
        "fault_phase_deg": info.phase_deg,
        **{f"{k}_hz": freqs[k] for k in ("bpfi", "bpfo", "bsf", "ftf", "fvc")},
        **{f"{k}_order": freqs[f"{k}_order"] for k in ("bpfi", "bpfo", "bsf", "ftf", "fvc")},
        **{f"{k}_eff_hz": freqs[k] for k in ("bpfi", "bpfo", "bsf", "ftf")},
        "snr_db": math.inf, "noise_kind": "none", "noise_seed": 0,
        "machine_bearings": [MachineBearing.of(LOCATIONS[sensor], bearing_at(sensor), 1.0, 0.0)
                             for sensor in LOCATIONS],
    }
    record.update({name: recording.channels[name] for name in channels})
    return record


def common_channels(recordings: list[CwruRecording]) -> tuple[list[str], list[str]]:
    """(channels present in every recording, channels dropped because some lack them)."""
    every = [f"acc_{s}" for s in SENSORS]
    kept = [c for c in every if all(c in r.channels for r in recordings)]
    dropped = [c for c in every if c not in kept and any(c in r.channels for r in recordings)]
    return kept, dropped


def read_all(paths: Iterable[str | Path]) -> list[CwruRecording]:
    """Read every file; a file number given twice is an error."""
    recordings, seen = [], {}
    for path in paths:
        recording = read_cwru_mat(path)
        number = recording.info.number
        if number in seen:
            raise CwruError(f"{path}: file number {number} given twice (also {seen[number]})")
        seen[number] = path
        recordings.append(recording)
    if not recordings:
        raise CwruError("no CWRU files given")
    return recordings


def import_cwru(paths: Iterable[str | Path], out: str | Path, overwrite: bool = False) -> Path:
    """Write CWRU files as a dataset at ``out`` (one "test" record per file, the
    channels every file has); the manifest's config lists the files with their
    sha256, the table version and the channels dropped. Returns ``out``."""
    recordings = read_all(paths)
    channels, dropped = common_channels(recordings)
    config = {
        "source": "cwru", "table_version": TABLE_VERSION,
        "units": f"m/s^2 (g x {G})", "channels": channels, "dropped_channels": dropped,
        "files": [{"name": r.path.name, "number": r.info.number, "sha256": sha256_file(r.path),
                   "variables": f"X{r.variable_number:03d}", "rpm": r.rpm,
                   "rpm_source": r.rpm_source, "channels": list(r.channels)}
                  for r in recordings],
    }
    records = [cwru_record(r, channels) for r in recordings]
    return write_records(out, records, config, source="cwru", overwrite=overwrite)
