"""The record schema: columns, the class vocabulary, splits, the typed bearings.

A dataset directory holds::

    manifest.json                   written last: schema_version, source, package and
                                    package_version, layout (LAYOUTS; stored_noise when
                                    absent), config (the sweep or import config),
                                    seed, channels, columns, counts, runs (runs.parquet
                                    with rows and sha256) and shards (path, rows, bytes,
                                    sha256 of every records shard)
    runs.parquet                    one row per run: run_id, split and its parameters
                                    (generated: run_index, group, realization and one
                                    column per swept config key, e.g. ``fault.width_mm``;
                                    written by write_records: the record columns that
                                    are the same for every record of the run)
    records/part-NNNNN.parquet      one row per (run, noise level)
    journal.jsonl                   only while a generation is unfinished (datagen.generation)

Record columns (in this order, then the channels):

    record_id (string, unique), run_id (string: the run or measured recording the
        record comes from; every record of a run is in its split), split (string:
        train|val|test), machine_id (string: the machine, a draw of a randomized
        sweep's parameters or a test rig; "nominal" for the paper's machine),
        load (string: the load it ran under, as its source names it; "" if none),
    fault_type (string: one of FAULT_TYPES, normal|inner|outer|rolling_element|cage),
    fault_location (string: support_right|support_left|intermediate_right|
        intermediate_left, or e.g. drive_end for measured data),
    bearing_model (string, of the bearing at fault_location), fs (float64: the
        record's sampling rate, Hz), n_samples (int64),
    hp_speed_hz, lp_speed_hz (float64: the speed of each spool, Hz, the one place a
        record holds a speed, the mean over the record where it varies; the HP shaft
        is the reference of every order; lp is NaN on a machine with one shaft),
    tacho_hz (list<float32>, or null where the speed is constant: the HP shaft's
        instantaneous speed at every sample, Hz, as a tachometer gives it),
    fault_width_mm, fault_depth_mm (float64, 0 for normal), fault_phase_deg (float64),
    bpfi_hz, bpfo_hz, bsf_hz, ftf_hz, fvc_hz, bpfi_order, bpfo_order, bsf_order,
        ftf_order, fvc_order (float64, of the bearing at fault_location, also for
        normal records: the ground truth, kinematic, in Hz at the mean speed and as
        orders of that bearing's inner ring's speed),
    bpfi_eff_hz, bpfo_eff_hz, bsf_eff_hz, ftf_eff_hz (float64: the same lines as the
        run made them, with the mean slip of its rolling elements; the kinematic ones
        without slip),
    machine_bearings (list of struct, datagen.physics.bearings.MachineBearing: every bearing
        position of the machine with its geometry, its rings' speeds and its lines
        BPFI/BPFO/BSF/FTF as orders of hp_speed_hz; the same whatever the fault: what
        a detector may read, where the columns above are the truth),
    snr_db (float64, +inf for the clean signal), noise_kind (string: none|white|pink),
    noise_seed (int64, 0 for the clean signal),
    one list<float32> column per channel, field metadata {"unit": "m/s^2"}; the
        channels are exactly the columns whose name starts with "acc_" (simulated:
        acc_bR1_x, acc_bR1_y, acc_bL1_x, acc_bL1_y, acc_c_x, acc_c_y; measured
        CWRU data: acc_DE, acc_FE, acc_BA).

A run's records all carry its split: windows cut from one run never land in two
splits.

Layouts: ``stored_noise`` stores every record's signals. ``noise_at_read`` stores
each run's clean record (noise_kind none) only; the channels of its noisy records
are null, and the reader draws their noise again from the clean signal, the record's
snr_db, noise_kind and noise_seed (:func:`datagen.noise.noisy_channels`, every channel
in the manifest's order). Both give the same float32 samples: the writer adds the
noise to the float32 clean signal in either layout.
"""
from __future__ import annotations

from dataclasses import fields
import math
from typing import Iterable

import numpy as np
import pyarrow as pa
import pyarrow.dataset as ds
import pyarrow.parquet as pq

from ..physics.bearings import MachineBearing
from ..physics.faults import FAULT_KINDS, HEALTHY
from .errors import DatasetError

SCHEMA_VERSION = 3
UNIT = "m/s^2"
CHANNEL_PREFIX = "acc_"
MANIFEST = "manifest.json"
RUNS = "runs.parquet"
JOURNAL = "journal.jsonl"
# An overwritten dataset, kept in its folder until the one replacing it is complete.
PREVIOUS = ".previous"
RECORDS_DIR = "records"
STORED_NOISE, NOISE_AT_READ = "stored_noise", "noise_at_read"
LAYOUTS = (STORED_NOISE, NOISE_AT_READ)
TMP_SUFFIX = ".tmp"
SPLITS = ("train", "val", "test")
# The classes the diagnostic methods tell apart, healthy first: the fault kinds of the
# registry that are diagnosed (physics.faults), and the envelope line that marks each
# fault class, as (bearing line, multiple).
FAULT_TYPES = tuple(FAULT_KINDS)
CLASSES = tuple(kind.label for kind in FAULT_KINDS.values() if kind.diagnosed)
CLASS_LINES = {kind.label: kind.line for kind in FAULT_KINDS.values()
               if kind.diagnosed and kind.line is not None}
assert CLASSES[0] == HEALTHY

_STRING, _F64, _I64 = pa.string(), pa.float64(), pa.int64()
# Parquet names a list's child "element"; the schema says so, so it reads back equal.
SIGNAL = pa.list_(pa.field("element", pa.float32()))
BEARING = pa.struct([pa.field(f.name, {"str": _STRING, "float": _F64, "int": _I64}[f.type])
                     for f in fields(MachineBearing)])
MACHINE_BEARINGS = pa.list_(pa.field("element", BEARING))
METADATA_COLUMNS: tuple[tuple[str, pa.DataType], ...] = (
    ("record_id", _STRING), ("run_id", _STRING), ("split", _STRING), ("machine_id", _STRING),
    ("load", _STRING),
    ("fault_type", _STRING), ("fault_location", _STRING), ("bearing_model", _STRING),
    ("fs", _F64), ("n_samples", _I64), ("hp_speed_hz", _F64), ("lp_speed_hz", _F64),
    ("tacho_hz", SIGNAL),
    ("fault_width_mm", _F64), ("fault_depth_mm", _F64), ("fault_phase_deg", _F64),
    *((f"{name}_hz", _F64) for name in ("bpfi", "bpfo", "bsf", "ftf", "fvc")),
    *((f"{name}_order", _F64) for name in ("bpfi", "bpfo", "bsf", "ftf", "fvc")),
    *((f"{name}_eff_hz", _F64) for name in ("bpfi", "bpfo", "bsf", "ftf")),
    ("machine_bearings", MACHINE_BEARINGS),
    ("snr_db", _F64), ("noise_kind", _STRING), ("noise_seed", _I64),
)
METADATA_NAMES = tuple(name for name, _ in METADATA_COLUMNS)
# Metadata columns of one value per sample (the tachometer), read with the signals.
PER_SAMPLE_COLUMNS = tuple(name for name, kind in METADATA_COLUMNS if kind == SIGNAL)
# Columns that differ between the records of one run.
RECORD_LEVEL = ("record_id", "snr_db", "noise_kind", "noise_seed")
# Columns every shard must hold to be read (shards written by another tool included).
REQUIRED_COLUMNS = ("record_id", "split", "fault_type", "fs", "n_samples")


def record_schema(channels: Iterable[str]) -> pa.Schema:
    """The Arrow schema of a records shard with these channel columns."""
    channel_fields = []
    for name in channels:
        if not name.startswith(CHANNEL_PREFIX):
            raise DatasetError(f"channel {name!r}: a channel name starts with {CHANNEL_PREFIX!r}")
        channel_fields.append(pa.field(name, SIGNAL, metadata={"unit": UNIT}))
    return pa.schema([pa.field(n, t) for n, t in METADATA_COLUMNS] + channel_fields,
                     metadata={"schema_version": str(SCHEMA_VERSION)})


def _shown(metadata: dict | None) -> str:
    return str({k.decode(errors="replace"): v.decode(errors="replace")
                for k, v in (metadata or {}).items()})[:80]


def schema_difference(got: pa.Schema, expected: pa.Schema) -> str:
    """How a shard's schema differs from the record schema it should have, in a few
    words: its channels, else the first column missing, added, twice, of another type,
    field metadata (the unit) or nullability, their order, or the schema's metadata."""
    held = [n for n in got.names if n.startswith(CHANNEL_PREFIX)]
    listed = [n for n in expected.names if n.startswith(CHANNEL_PREFIX)]
    if held != listed:
        return f"channels {', '.join(held) or 'none'}; it lists {', '.join(listed)}"
    twice = [n for n in got.names if got.names.count(n) > 1]
    missing = [n for n in expected.names if n not in got.names]
    added = [n for n in got.names if n not in expected.names]
    if twice or missing or added:
        return (f"column {twice[0]} twice" if twice else f"no column {missing[0]}" if missing
                else f"column {added[0]}, which it does not list")
    for name in expected.names:
        field, wanted = got.field(name), expected.field(name)
        if field.type != wanted.type:
            return f"column {name} of type {field.type}; it lists {wanted.type}"
        if field.metadata != wanted.metadata:
            return f"column {name} with metadata {_shown(field.metadata)}; it lists " \
                   f"{_shown(wanted.metadata)}"
        if field.nullable != wanted.nullable:
            return f"column {name} {'nullable' if field.nullable else 'not nullable'}"
    if got.names != expected.names:
        return "the columns in another order"
    return f"schema metadata {_shown(got.metadata)}; it lists {_shown(expected.metadata)}"


def channels_of(record: dict) -> list[str]:
    """The channel names of a record dict, in its order."""
    return [k for k in record if k.startswith(CHANNEL_PREFIX)]


def machine_of(value) -> tuple[MachineBearing, ...]:
    """A record's machine_bearings value (a list of dicts, as Arrow gives it back, or
    of MachineBearing) as MachineBearing entries."""
    if value is None:
        raise DatasetError("machine_bearings: null; every record lists its machine's bearings")
    return tuple(b if isinstance(b, MachineBearing) else MachineBearing(**b) for b in value)


def signal_column(arrays: list[np.ndarray | None]) -> pa.Array:
    """A list<float32> column of 1-D arrays (None: a null entry)."""
    lengths = np.array([0 if a is None else len(a) for a in arrays], dtype=np.int64)
    offsets = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int32)
    present = [np.asarray(a, dtype=np.float32) for a in arrays if a is not None]
    values = np.concatenate(present) if present else np.zeros(0, np.float32)
    mask = np.array([a is None for a in arrays])
    return pa.ListArray.from_arrays(pa.array(offsets), pa.array(values, type=pa.float32()),
                                    type=SIGNAL, mask=pa.array(mask) if mask.any() else None)


def simulated_record(metadata: dict, channels: dict[str, np.ndarray], *, record_id: str,
                     run_id: str, split: str, machine_id: str = "nominal",
                     snr_db: float = math.inf, noise_kind: str = "none",
                     noise_seed: int = 0) -> dict:
    """A record dict from a simulation's metadata and channels (float32; None: a
    signal drawn at read time, layout noise_at_read)."""
    return {"record_id": record_id, "run_id": run_id, "split": split,
            "machine_id": machine_id, "load": "", **metadata,
            "snr_db": snr_db, "noise_kind": noise_kind, "noise_seed": noise_seed,
            **{name: None if x is None else np.asarray(x, dtype=np.float32)
               for name, x in channels.items()}}


def _cell(value):
    """A record dict's value as Arrow takes it (a machine as plain dicts)."""
    if isinstance(value, (tuple, list)) and value and isinstance(value[0], MachineBearing):
        return [b.as_dict() for b in value]
    return value


def records_table(records: list[dict], channels: list[str]) -> pa.Table:
    """A records table from record dicts holding every metadata column and channel.

    Channel values are 1-D arrays (cast to float32); a missing or unknown key, or
    a channel whose length is not n_samples, raises DatasetError.
    """
    schema = record_schema(channels)
    expected = set(schema.names)
    for record in records:
        keys = set(record)
        if keys != expected:
            missing, extra = sorted(expected - keys), sorted(keys - expected)
            what = f"missing {missing[0]!r}" if missing else f"unknown column {extra[0]!r}"
            raise DatasetError(f"record {record.get('record_id')!r}: {what}")
        for name in [*channels, "tacho_hz"]:
            if record[name] is not None and len(record[name]) != record["n_samples"]:
                raise DatasetError(f"record {record['record_id']!r}: {name} has "
                                   f"{len(record[name])} samples, "
                                   f"n_samples = {record['n_samples']}")
    columns = [signal_column([r[name] for r in records]) if kind == SIGNAL
               else pa.array([_cell(r[name]) for r in records], type=kind)
               for name, kind in METADATA_COLUMNS]
    columns += [signal_column([r[name] for r in records]) for name in channels]
    return pa.Table.from_arrays(columns, schema=schema)


# Shards carry a CRC per page, checked wherever records are read: a damaged page is
# an error, not changed samples (datagen verify checks the whole file's sha256).
PARQUET_FORMAT = ds.ParquetFileFormat(
    default_fragment_scan_options=ds.ParquetFragmentScanOptions(page_checksum_verification=True))


def encode_shard(runs: pa.Table | list[pa.Table]) -> bytes:
    """Parquet bytes of a records table, or of several (the records of one run each),
    each its own row group, so that a reader of one split skips the row groups of the
    others by their statistics: zstd, byte-stream-split float signals,
    dictionary-encoded strings. The same tables give the same bytes."""
    tables = [runs] if isinstance(runs, pa.Table) else list(runs)
    schema = tables[0].schema
    strings = [f.name for f in schema if f.type == pa.string()]
    floats = [f.name for f in schema if f.type == SIGNAL]
    sink = pa.BufferOutputStream()
    with pq.ParquetWriter(sink, schema, compression="zstd", use_dictionary=strings,
                          use_byte_stream_split=floats,
                          write_statistics=[n for n, t in METADATA_COLUMNS
                                            if not pa.types.is_list(t)],
                          write_page_checksum=True) as writer:
        for table in tables:
            writer.write_table(table, row_group_size=max(1, table.num_rows))
    return sink.getvalue().to_pybytes()


def table_bytes(table: pa.Table) -> bytes:
    """Parquet bytes of a small metadata table (runs.parquet)."""
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink, compression="zstd", write_page_checksum=True)
    return sink.getvalue().to_pybytes()


def shard_name(index: int) -> str:
    """Path of records shard ``index`` relative to the dataset root."""
    return f"{RECORDS_DIR}/part-{index:05d}.parquet"
