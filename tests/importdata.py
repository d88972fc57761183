"""What the import tests write: a synthetic bearing signal with a known BPFI, the
same channels in every supported file format, and label tables (CSV and TOML)."""
from __future__ import annotations

import csv
from pathlib import Path
import wave

import h5py
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import scipy.io

G = 9.80665
# The CWRU drive-end bearing's data-sheet geometry (SKF 6205): BPFI 5.4152 x shaft.
GEOMETRY = {"n_balls": 9, "ball_diameter_mm": 7.94, "pitch_diameter_mm": 39.04}
BPFI_ORDER = 5.4152
FORMATS = ("mat", "mat73", "npy", "npz", "csv", "txt", "wav", "parquet")
SUFFIX = {"mat": ".mat", "mat73": ".mat", "npy": ".npy", "npz": ".npz", "csv": ".csv",
          "txt": ".txt", "wav": ".wav", "parquet": ".parquet"}


def inner_race_signal(fs: float, n: int, shaft_hz: float, seed: int = 0,
                      resonance_hz: float = 3000.0) -> np.ndarray:
    """An inner-race fault's vibration (g), (n,): an impact at every pass of a ball
    (BPFI = 5.4152 x shaft_hz), each ringing a resonance down in 1 ms, their strength
    modulated once per revolution (the defect turning through the load zone), in
    white noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / fs
    bpfi = BPFI_ORDER * shaft_hz
    x = np.zeros(n)
    ring = np.arange(int(0.01 * fs)) / fs
    pulse = np.exp(-ring / 1e-3) * np.sin(2 * np.pi * resonance_hz * ring)
    for k in range(int(t[-1] * bpfi)):
        start = int(round(k / bpfi * fs))
        strength = 1.0 + 0.5 * np.cos(2 * np.pi * shaft_hz * k / bpfi)
        stop = min(n, start + len(pulse))
        x[start:stop] += strength * pulse[:stop - start]
    return x + rng.normal(0.0, 0.3, n)


def write_channels(fmt: str, path: Path, channels: dict[str, np.ndarray], fs: float,
                   rpm: float) -> dict[str, str]:
    """Write named 1-D channels (and, where the format has variables, the rate as
    ``fs`` and the speed as ``rpm``) in format ``fmt``; returns the source spec of
    each channel for a label table."""
    names = list(channels)
    stacked = np.column_stack([channels[k] for k in names])
    if fmt == "mat":
        scipy.io.savemat(path, {**{k: v[:, None] for k, v in channels.items()},
                                "fs": fs, "rpm": rpm}, do_compression=True)
    elif fmt == "mat73":
        write_mat73(path, {**{k: v[None, :] for k, v in channels.items()},
                           "fs": np.array([[fs]]), "rpm": np.array([[rpm]])})
    elif fmt == "npy":
        np.save(path, stacked)
        return {k: f"[{i}]" for i, k in enumerate(names)}
    elif fmt == "npz":
        np.savez_compressed(path, **channels, fs=fs, rpm=rpm)
    elif fmt == "csv":
        with open(path, "w", newline="") as f:
            writer = csv.writer(f)
            writer.writerow([*names, "rpm"])
            writer.writerows([[repr(float(v)) for v in row] + [rpm] for row in stacked])
    elif fmt == "txt":
        np.savetxt(path, stacked, delimiter="\t", fmt="%.17g")
        return {k: f"[{i}]" for i, k in enumerate(names)}
    elif fmt == "wav":
        write_wav(path, stacked / full_scale(stacked), fs)
        return {k: f"[{i}]" for i, k in enumerate(names)}
    elif fmt == "parquet":
        pq.write_table(pa.table({**channels, "rpm": np.full(len(stacked), rpm)}), path)
    return {k: k for k in names}


def full_scale(values: np.ndarray) -> float:
    """The value a WAV file's full scale stands for: above every sample."""
    return float(np.abs(values).max()) * 1.25


def write_wav(path: Path, fractions: np.ndarray, fs: float) -> None:
    """16-bit PCM of fractions of full scale (n, channels)."""
    with wave.open(str(path), "wb") as w:
        w.setnchannels(fractions.shape[1])
        w.setsampwidth(2)
        w.setframerate(int(fs))
        w.writeframes(np.clip(np.round(fractions * 32768), -32768, 32767).astype("<i2").tobytes())


def write_mat73(path: Path, variables: dict[str, np.ndarray]) -> None:
    """A MATLAB 7.3 file: HDF5 behind a 512-byte header, each variable a dataset with
    its MATLAB class (arrays stored transposed, as MATLAB does)."""
    with h5py.File(path, "w", userblock_size=512) as f:
        for name, value in variables.items():
            f.create_dataset(name, data=value).attrs["MATLAB_class"] = np.bytes_("double")
    with open(path, "r+b") as f:
        f.write(b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created by: the tests".ljust(116)
                + b"\x00" * 8 + b"\x00\x02IM")


def toml_value(value) -> str:
    if isinstance(value, dict):
        return "{ " + ", ".join(f'"{k}" = {toml_value(v)}' for k, v in value.items()) + " }"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    return repr(value)


def write_toml_table(path: Path, rows: list[dict], defaults: dict | None = None) -> Path:
    """A TOML label table: [defaults] and one [[recording]] per row."""
    lines = []
    if defaults:
        lines.append("[defaults]")
        lines += [f"{k} = {toml_value(v)}" for k, v in defaults.items()]
    for row in rows:
        lines.append("[[recording]]")
        lines += [f"{k} = {toml_value(v)}" for k, v in row.items()]
    path.write_text("\n".join(lines) + "\n")
    return path


def csv_cell(key: str, value) -> str:
    """A CSV cell: channels as ``acc_X=SOURCE; ...``, bearings as ``position:SPEC; ...``
    (a geometry SPEC as ``n_balls=9,ball_diameter_mm=...``), profiles as ``t:hz; ...``."""
    if isinstance(value, str):
        return value
    if key == "channels":
        return "; ".join(f"{k}={v}" for k, v in value.items())
    if key == "bearings":
        return "; ".join(f"{k}:" + (v if isinstance(v, str) else
                                    ",".join(f"{gk}={gv}" for gk, gv in v.items()))
                         for k, v in value.items())
    if key == "speed_profile_hz":
        return "; ".join(f"{t}:{f}" for t, f in value)
    return str(value)


def write_csv_table(path: Path, rows: list[dict]) -> Path:
    """A CSV label table of the union of the rows' keys (empty cells where left out)."""
    keys = list(dict.fromkeys(k for row in rows for k in row))
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(keys)
        writer.writerows([[csv_cell(k, row[k]) if k in row else "" for k in keys] for row in rows])
    return path
