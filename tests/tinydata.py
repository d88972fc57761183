"""Helpers that write tiny datasets with the record schema's columns, for the tests of
the windows, the methods and the features (imported by them; not a test module)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from datagen import simulate
from datagen.physics.bearings import Bearing, MachineBearing
from datagen.dataset import CLASSES, MACHINE_BEARINGS, METADATA_COLUMNS
from diagnostics.representations.windows import WindowSpec, load_windows

SIM_CHANNELS = ("acc_bR1_x", "acc_bR1_y", "acc_bL1_x", "acc_bL1_y", "acc_c_x", "acc_c_y")
JIS6306 = Bearing("JIS6306", 63.9e-3, 40.1e-3, 8, 13.34e9, 5e-6)
JIS6306_ORDERS = {"bpfi": 4.9154, "bpfo": 3.0846, "bsf": 2.0705, "ftf": 0.3856, "fvc": 3.0846}


def one_bearing_machine(position: str = "support_right") -> list[MachineBearing]:
    """machine_bearings of a machine with one JIS6306, its inner ring on the HP shaft."""
    return [MachineBearing.of(position, JIS6306, 1.0, 0.0)]


def machine_with_lines(shaft_order: float, bpfi: float, bpfo: float, bsf: float, ftf: float,
                       position: str = "support_right") -> list[MachineBearing]:
    """A machine with one bearing of these lines, as orders of the reference shaft."""
    return [MachineBearing(position, "TEST", 8, 10.0, 50.0, 0.0, shaft_order, 0.0, bpfi, bpfo,
                           bsf, ftf)]


def synthetic_row(record_id: str, split: str, fault_type: str, channels: dict[str, np.ndarray],
                  fs: float = 25600.0, shaft_hz: float = 30.0, **fields) -> dict:
    """One record with every schema column: a JIS6306 at support_right, its inner ring
    at shaft_hz."""
    n = len(next(iter(channels.values())))
    row = {"record_id": record_id, "run_id": record_id.split("/")[0], "split": split,
           "machine_id": "nominal", "load": "", "tacho_hz": None, "fault_type": fault_type, "fault_location": "support_right", "bearing_model": "JIS6306",
           "fs": fs, "n_samples": n, "hp_speed_hz": shaft_hz, "lp_speed_hz": shaft_hz / 1.5,
           "machine_bearings": one_bearing_machine(),
           "fault_width_mm": 0.0 if fault_type == "normal" else 0.3,
           "fault_depth_mm": 0.0 if fault_type == "normal" else 2.5, "fault_phase_deg": 0.0,
           "snr_db": math.inf, "noise_kind": "none", "noise_seed": 0}
    for name, order in JIS6306_ORDERS.items():
        row[f"{name}_order"] = order
        row[f"{name}_hz"] = order * shaft_hz
        if name != "fvc":
            row[f"{name}_eff_hz"] = order * shaft_hz
    row.update(fields)
    row.update(channels)
    return row


def simulated_row(record_id: str, split: str, fault: str = "inner", hp_speed_hz: float = 30.0,
                  duration_s: float = 0.2, snr_db: float = math.inf, seed: int = 0) -> dict:
    """One record from a short simulation, white noise added at snr_db (inf: clean)."""
    result = simulate(overrides={"fault.type": fault, "operating.hp_speed_hz": hp_speed_hz,
                                 "simulation.duration_s": duration_s})
    rng = np.random.default_rng(seed)
    channels = {}
    for name, x in result.channels.items():
        if math.isfinite(snr_db):
            x = x + rng.standard_normal(x.size) * math.sqrt(np.mean(x ** 2) / 10 ** (snr_db / 10))
        channels[name] = x
    return {**result.metadata, "record_id": record_id, "run_id": record_id.split("/")[0],
            "split": split, "machine_id": "nominal", "load": "", "snr_db": snr_db,
            "noise_kind": "white" if math.isfinite(snr_db) else "none", "noise_seed": seed,
            **channels}


def write_shards(root: Path, rows: list[dict], rows_per_group: int | None = None,
                 n_shards: int = 1) -> Path:
    """Write rows as <root>/records/part-NNNNN.parquet shards with no manifest (as
    another tool would); returns root."""
    folder = Path(root) / "records"
    folder.mkdir(parents=True, exist_ok=True)
    channels = [k for k in rows[0] if k.startswith("acc_")]
    fields = ([pa.field(n, t) for n, t in METADATA_COLUMNS]
              + [pa.field(c, pa.list_(pa.float32()), metadata={"unit": "m/s^2"}) for c in channels])
    schema = pa.schema(fields)
    per_shard = math.ceil(len(rows) / n_shards)
    for shard in range(n_shards):
        part = rows[shard * per_shard:(shard + 1) * per_shard]
        columns = {}
        for f in fields:
            if f.name.startswith("acc_") or f.name == "tacho_hz":
                columns[f.name] = [None if r[f.name] is None
                                   else np.asarray(r[f.name], dtype=np.float32) for r in part]
            elif f.type == MACHINE_BEARINGS:
                columns[f.name] = [[b.as_dict() for b in r[f.name]] for r in part]
            else:
                columns[f.name] = [r[f.name] for r in part]
        pq.write_table(pa.table(columns, schema=schema), folder / f"part-{shard:05d}.parquet",
                       row_group_size=rows_per_group)
    return Path(root)


def ramp_rows(n_records: int, n_samples: int, splits=("train",)) -> list[dict]:
    """Records whose samples read record_number * 1e5 + sample_index (exact in float32)."""
    rows = []
    for i in range(n_records):
        value = i * 100_000 + np.arange(n_samples, dtype=np.float64)
        rows.append(synthetic_row(f"run{i}/clean", splits[i % len(splits)], CLASSES[i % 4],
                                  {"acc_bR1_y": value, "acc_c_x": -value}))
    return rows


def windows_of(root, split, **spec):
    """load_windows of a WindowSpec(**spec), with X in memory: (X, y, meta)."""
    X, y, meta = load_windows(root, split, WindowSpec(**spec))
    return np.asarray(X), y, meta
