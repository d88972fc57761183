"""The dataset layout, its schema, the writer, the reader, ``info`` and ``verify``.

This module owns the record schema. A dataset directory holds::

    manifest.json                   written last: schema_version, source, package and
                                    package_version, config (the sweep or import config),
                                    seed, channels, columns, counts, runs (runs.parquet
                                    with rows and sha256) and shards (path, rows, bytes,
                                    sha256 of every records shard)
    runs.parquet                    one row per run: run_id, split and its parameters
                                    (generated: run_index, group, realization and one
                                    column per swept config key, e.g. ``fault.width_mm``;
                                    written by write_records: the record columns that
                                    are the same for every record of the run)
    records/part-NNNNN.parquet      one row per (run, noise level)
    journal.jsonl                   only while a generation is unfinished (datagen.generate)

Record columns (in this order, then the channels):

    record_id (string, unique), run_id (string), split (string: train|val|test),
    fault_type (string: normal|inner|outer|rolling_element),
    fault_location (string: support_right|support_left|intermediate_right|
        intermediate_left, or e.g. drive_end for measured data),
    bearing_model (string, of the bearing at fault_location), fs (float64, Hz),
    n_samples (int64),
    hp_speed_hz, lp_speed_hz, hp_speed_rpm, lp_speed_rpm, speed_ratio (float64),
    order_reference_hz (float64: shaft speed of the faulted bearing's inner ring,
        the reference of every *_order column),
    fault_width_mm, fault_depth_mm (float64, 0 for normal), fault_phase_deg (float64),
    bpfi_hz, bpfo_hz, bsf_hz, ftf_hz, fvc_hz, bpfi_order, bpfo_order, bsf_order,
        ftf_order, fvc_order (float64, of the bearing at fault_location, also for
        normal records),
    machine_bearings (string: JSON list of every bearing position of the machine with
        its model, inner-ring speed and BPFI/BPFO/BSF/FTF in Hz, the same whatever
        the fault: what a detector may read, where the columns above are the truth),
    snr_db (float64, +inf for the clean signal), noise_kind (string: none|white|pink),
    noise_seed (int64, 0 for the clean signal),
    one list<float32> column per channel, field metadata {"unit": "m/s^2"}; the
        channels are exactly the columns whose name starts with "acc_" (simulated:
        acc_bR1_x, acc_bR1_y, acc_bL1_x, acc_bL1_y, acc_c_x, acc_c_y; measured
        CWRU data: acc_DE, acc_FE, acc_BA).

Every file is written under a temporary name and renamed into place, the
manifest last, so a reader never sees a half-written shard. A run's records all
carry its split: windows cut from one run never land in two splits.
"""
from __future__ import annotations

from dataclasses import dataclass
import hashlib
import json
import math
import os
from pathlib import Path
import shutil
from typing import Any, Iterable, Iterator

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.dataset as ds
import pyarrow.parquet as pq

from . import __version__

SCHEMA_VERSION = 2
UNIT = "m/s^2"
CHANNEL_PREFIX = "acc_"
MANIFEST = "manifest.json"
RUNS = "runs.parquet"
JOURNAL = "journal.jsonl"
# An overwritten dataset, kept in its folder until the one replacing it is complete.
PREVIOUS = ".previous"
RECORDS_DIR = "records"
TMP_SUFFIX = ".tmp"
FAULT_TYPE_NAMES = {"none": "normal", "inner": "inner", "outer": "outer", "ball": "rolling_element"}
SPLITS = ("train", "val", "test")

_STRING, _F64, _I64 = pa.string(), pa.float64(), pa.int64()
# Parquet names a list's child "element"; the schema says so, so it reads back equal.
SIGNAL = pa.list_(pa.field("element", pa.float32()))
METADATA_COLUMNS: tuple[tuple[str, pa.DataType], ...] = (
    ("record_id", _STRING), ("run_id", _STRING), ("split", _STRING),
    ("fault_type", _STRING), ("fault_location", _STRING), ("bearing_model", _STRING),
    ("fs", _F64), ("n_samples", _I64),
    ("hp_speed_hz", _F64), ("lp_speed_hz", _F64), ("hp_speed_rpm", _F64),
    ("lp_speed_rpm", _F64), ("speed_ratio", _F64), ("order_reference_hz", _F64),
    ("fault_width_mm", _F64), ("fault_depth_mm", _F64), ("fault_phase_deg", _F64),
    *((f"{name}_hz", _F64) for name in ("bpfi", "bpfo", "bsf", "ftf", "fvc")),
    *((f"{name}_order", _F64) for name in ("bpfi", "bpfo", "bsf", "ftf", "fvc")),
    ("machine_bearings", _STRING),
    ("snr_db", _F64), ("noise_kind", _STRING), ("noise_seed", _I64),
)
METADATA_NAMES = tuple(name for name, _ in METADATA_COLUMNS)
# Columns that differ between the records of one run.
RECORD_LEVEL = ("record_id", "snr_db", "noise_kind", "noise_seed")


class DatasetError(Exception):
    """A problem with a dataset (layout, file, contents), described in one line."""


def first_line(exc: BaseException) -> str:
    """The first line of an exception's message, or its type's name if it has none."""
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def record_schema(channels: Iterable[str]) -> pa.Schema:
    """The Arrow schema of a records shard with these channel columns."""
    channel_fields = []
    for name in channels:
        if not name.startswith(CHANNEL_PREFIX):
            raise DatasetError(f"channel {name!r}: a channel name starts with {CHANNEL_PREFIX!r}")
        channel_fields.append(pa.field(name, SIGNAL, metadata={"unit": UNIT}))
    return pa.schema([pa.field(n, t) for n, t in METADATA_COLUMNS] + channel_fields,
                     metadata={"schema_version": str(SCHEMA_VERSION)})


def channels_of(record: dict) -> list[str]:
    """The channel names of a record dict, in its order."""
    return [k for k in record if k.startswith(CHANNEL_PREFIX)]


def _list_column(arrays: list[np.ndarray]) -> pa.Array:
    lengths = np.array([len(a) for a in arrays], dtype=np.int64)
    offsets = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int32)
    values = np.concatenate([np.asarray(a, dtype=np.float32) for a in arrays]) if arrays \
        else np.zeros(0, np.float32)
    return pa.ListArray.from_arrays(pa.array(offsets), pa.array(values, type=pa.float32()),
                                    type=SIGNAL)


def simulated_record(metadata: dict, channels: dict[str, np.ndarray], *, record_id: str,
                     run_id: str, split: str, snr_db: float = math.inf,
                     noise_kind: str = "none", noise_seed: int = 0) -> dict:
    """A record dict from a simulation's metadata and channels (float32), with the
    fault type in the records' spelling (none -> normal, ball -> rolling_element)."""
    meta = dict(metadata)
    meta["fault_type"] = FAULT_TYPE_NAMES[meta["fault_type"]]
    return {"record_id": record_id, "run_id": run_id, "split": split, **meta,
            "snr_db": snr_db, "noise_kind": noise_kind, "noise_seed": noise_seed,
            **{name: np.asarray(x, dtype=np.float32) for name, x in channels.items()}}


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
        for name in channels:
            if len(record[name]) != record["n_samples"]:
                raise DatasetError(f"record {record['record_id']!r}: {name} has "
                                   f"{len(record[name])} samples, "
                                   f"n_samples = {record['n_samples']}")
    columns = [pa.array([r[name] for r in records], type=kind) for name, kind in METADATA_COLUMNS]
    columns += [_list_column([r[name] for r in records]) for name in channels]
    return pa.Table.from_arrays(columns, schema=schema)


# Shards carry a CRC per page, checked wherever records are read: a damaged page is
# an error, not changed samples (datagen verify checks the whole file's sha256).
PARQUET_FORMAT = ds.ParquetFileFormat(
    default_fragment_scan_options=ds.ParquetFragmentScanOptions(page_checksum_verification=True))


def encode_shard(table: pa.Table) -> bytes:
    """Parquet bytes of a records table: zstd, byte-stream-split float signals,
    dictionary-encoded strings. The same table gives the same bytes."""
    strings = [f.name for f in table.schema if f.type == pa.string()]
    floats = [f.name for f in table.schema if pa.types.is_list(f.type)]
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink, compression="zstd", use_dictionary=strings,
                   use_byte_stream_split=floats, write_statistics=METADATA_NAMES,
                   write_page_checksum=True)
    return sink.getvalue().to_pybytes()


def shard_name(index: int) -> str:
    """Path of records shard ``index`` relative to the dataset root."""
    return f"{RECORDS_DIR}/part-{index:05d}.parquet"


def sha256_file(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def write_atomic(path: Path, data: bytes) -> dict:
    """Write ``data`` to ``path`` via a temporary name and os.replace; returns
    {"bytes": size, "sha256": hex}."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + TMP_SUFFIX)
    try:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError:
        if tmp.is_file():
            tmp.unlink()
        raise
    return {"bytes": len(data), "sha256": hashlib.sha256(data).hexdigest()}


def _json_ready(value: Any) -> Any:
    """Non-finite floats as strings, so manifest.json stays standard JSON."""
    if isinstance(value, dict):
        return {k: _json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return value


def write_json_atomic(path: Path, value: Any) -> None:
    write_atomic(path, (json.dumps(_json_ready(value), indent=2, sort_keys=True) + "\n").encode())


def table_bytes(table: pa.Table) -> bytes:
    """Parquet bytes of a small metadata table (runs.parquet)."""
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink, compression="zstd", write_page_checksum=True)
    return sink.getvalue().to_pybytes()


def is_empty_dir(root: Path) -> bool:
    """Whether ``root`` is absent or an empty directory."""
    return not root.exists() or (root.is_dir() and not any(root.iterdir()))


def is_dataset_dir(root: Path) -> bool:
    """Whether ``root`` holds a dataset, a generation in progress, or the dataset an
    overwrite set aside (PREVIOUS)."""
    return any(path.is_file() for path in (root / MANIFEST, root / JOURNAL,
                                           root / PREVIOUS / MANIFEST))


def check_output_dir(root: Path, overwrite: bool, hint: str = "--overwrite to replace the dataset"
                     ) -> None:
    """Raise unless ``root`` is absent, empty, or (with overwrite) a dataset; ``hint``
    says what the caller's user can pass instead."""
    if root.exists() and not root.is_dir():
        raise DatasetError(f"{root}: exists and is not a directory")
    if is_empty_dir(root):
        return
    if not overwrite:
        raise DatasetError(f"{root}: not empty; pass {hint}")
    if not is_dataset_dir(root):
        raise DatasetError(f"{root}: not empty and not a dataset; refusing to overwrite it")


def clear_output_dir(root: Path, keep: tuple[str, ...] = ()) -> None:
    """Empty a directory that :func:`check_output_dir` accepted, but for the entries
    named in ``keep``, then create it."""
    if root.exists():
        for child in root.iterdir():
            if child.name not in keep:
                shutil.rmtree(child) if child.is_dir() else child.unlink()
    root.mkdir(parents=True, exist_ok=True)


def shard_entry(root: Path, index: int, data: bytes, rows: int) -> dict:
    """Write shard ``index`` atomically; its manifest entry."""
    name = shard_name(index)
    return {"index": index, "path": name, "rows": rows, **write_atomic(root / name, data)}


def write_manifest(root: Path, *, source: str, config: dict, seed: int | None,
                   channels: list[str], shards: list[dict], runs: dict,
                   package_version: str) -> dict:
    """Count the records of ``shards`` and write manifest.json (the last file written)."""
    shards = sorted(shards, key=lambda s: s["index"])
    meta = pd.concat([pq.read_table(root / s["path"], columns=["split", "fault_type"]).to_pandas()
                      for s in shards]) if shards else pd.DataFrame(columns=["split", "fault_type"])
    schema = record_schema(channels)
    manifest = {
        "schema_version": SCHEMA_VERSION,
        "source": source,
        "package": "rotorbench",
        "package_version": package_version,
        "seed": seed,
        "config": config,
        "channels": channels,
        "columns": [{"name": f.name, "type": str(f.type),
                     **({"unit": UNIT} if f.name in channels else {})} for f in schema],
        "counts": {"runs": runs["rows"], "records": int(len(meta)), "shards": len(shards),
                   **{col: {k: int(v) for k, v in meta[col].value_counts().sort_index().items()}
                      for col in ("split", "fault_type")}},
        "runs": runs,
        "shards": shards,
    }
    write_json_atomic(root / MANIFEST, manifest)
    return manifest


def _check_splits(run_split: dict[str, str], run_id: str, split: str) -> None:
    if split not in SPLITS:
        raise DatasetError(f"run {run_id!r}: split = {split!r}: expected one of "
                           + ", ".join(SPLITS))
    if run_split.setdefault(run_id, split) != split:
        raise DatasetError(f"run {run_id!r} is in two splits ({run_split[run_id]}, {split}); "
                           "splits are assigned per run")


def write_records(root: str | Path, records: Iterable[dict], config: dict, *,
                  seed: int | None = None, max_shard_mb: float = 64.0, overwrite: bool = False,
                  source: str = "import") -> Path:
    """Write record dicts (every metadata column and the same channels, e.g. from a
    measured-data importer) into the dataset layout at ``root``, manifest included.

    config: the importer's configuration, stored in the manifest. Shards hold
    whole runs, at most max_shard_mb of in-memory Arrow data each (or one run).
    Returns the root.
    """
    root = Path(root)
    check_output_dir(root, overwrite)
    records = list(records)
    if not records:
        raise DatasetError("write_records: no records")
    channels = channels_of(records[0])
    run_split: dict[str, str] = {}
    ids = set()
    for r in records:
        _check_splits(run_split, r.get("run_id"), r.get("split"))
        if r.get("record_id") in ids:
            raise DatasetError(f"record_id {r.get('record_id')!r} appears twice")
        ids.add(r.get("record_id"))
    by_run: dict[str, list[dict]] = {}
    for r in records:
        by_run.setdefault(r["run_id"], []).append(r)
    tables = [records_table(group, channels) for group in by_run.values()]
    clear_output_dir(root)
    shards, pending, size = [], [], 0
    for table in tables:
        if pending and size + table.nbytes > max_shard_mb * 1e6:
            shards.append(_write_pending(root, len(shards), pending))
            pending, size = [], 0
        pending.append(table)
        size += table.nbytes
    if pending:
        shards.append(_write_pending(root, len(shards), pending))
    run_cols = [c for c in METADATA_NAMES if c not in RECORD_LEVEL]
    runs_df = pd.DataFrame([{c: rs[0][c] for c in run_cols} for rs in by_run.values()])
    runs = {"path": RUNS, "rows": len(runs_df),
            **write_atomic(root / RUNS, table_bytes(pa.Table.from_pandas(runs_df,
                                                                          preserve_index=False)))}
    write_manifest(root, source=source, config=config, seed=seed, channels=channels,
                   shards=shards, runs=runs, package_version=__version__)
    return root


def _write_pending(root: Path, index: int, tables: list[pa.Table]) -> dict:
    table = pa.concat_tables(tables)
    return shard_entry(root, index, encode_shard(table), table.num_rows)


def _filter_expression(filters: Any, split: str | None) -> pc.Expression | None:
    """A pyarrow expression from an Expression or a {column: value or list} dict."""
    if filters is None:
        filters = {}
    if isinstance(filters, pc.Expression):
        expr = filters
    else:
        expr = None
        for key, value in dict(filters).items():
            term = (pc.field(key).isin(list(value)) if isinstance(value, (list, tuple, set))
                    else pc.field(key) == value)
            expr = term if expr is None else expr & term
    if split is not None:
        term = pc.field("split") == split
        expr = term if expr is None else expr & term
    return expr


@dataclass(frozen=True)
class DatasetInfo:
    """An opened dataset: its root and manifest, and readers over its records."""

    root: Path
    manifest: dict

    @property
    def channels(self) -> list[str]:
        return list(self.manifest["channels"])

    @property
    def schema(self) -> pa.Schema:
        return record_schema(self.channels)

    @property
    def shard_paths(self) -> list[Path]:
        return [self.root / s["path"] for s in self.manifest["shards"]]

    def arrow(self) -> ds.Dataset:
        """The records as a pyarrow.dataset.Dataset (the manifest's shards only)."""
        return ds.dataset([str(p) for p in self.shard_paths], schema=self.schema,
                          format=PARQUET_FORMAT)

    def records(self, columns: list[str] | None = None, filters: Any = None,
                split: str | None = None, batch_size: int = 64) -> Iterator[pa.RecordBatch]:
        """Iterate record batches (at most batch_size rows each), all columns by default.

        filters: a pyarrow.compute Expression or a dict {column: value or list}.
        """
        self._check_columns(columns)
        try:
            yield from self.arrow().to_batches(columns=columns, batch_size=batch_size,
                                               filter=_filter_expression(filters, split))
        except (pa.ArrowException, OSError) as exc:
            raise DatasetError(f"{self.root}: cannot read the records ({first_line(exc)}); "
                               "run datagen verify") from None

    def read(self, columns: list[str] | None = None, filters: Any = None,
             split: str | None = None) -> pd.DataFrame:
        """Records as a DataFrame; the metadata columns only, unless ``columns`` names
        channels (they come as float32 numpy arrays)."""
        columns = list(METADATA_NAMES) if columns is None else columns
        self._check_columns(columns)
        try:
            table = self.arrow().to_table(columns=columns,
                                          filter=_filter_expression(filters, split))
        except (pa.ArrowException, OSError) as exc:
            raise DatasetError(f"{self.root}: cannot read the records ({first_line(exc)}); "
                               "run datagen verify") from None
        return table.to_pandas()

    def runs(self) -> pd.DataFrame:
        """runs.parquet: one row per run."""
        return pd.read_parquet(self.root / RUNS)

    def _check_columns(self, columns: list[str] | None) -> None:
        for name in columns or []:
            if name not in self.schema.names:
                raise DatasetError(f"{self.root}: no column {name!r}; the records have "
                                   + ", ".join(self.schema.names))


def open_dataset(root: str | Path) -> DatasetInfo:
    """Open a dataset directory (reads and checks manifest.json)."""
    root = Path(root)
    path = root / MANIFEST
    if not root.is_dir():
        raise DatasetError(f"{root}: no such folder" if not root.exists()
                           else f"{root}: a file, not a dataset folder")
    if not path.is_file():
        hint = (" (a generation in progress or interrupted: run datagen generate --resume)"
                if (root / JOURNAL).is_file() else "")
        raise DatasetError(f"{root}: no {MANIFEST}; not a dataset{hint}")
    try:
        manifest = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise DatasetError(f"{path}: cannot read the manifest ({err})") from None
    version = manifest.get("schema_version") if isinstance(manifest, dict) else None
    if version != SCHEMA_VERSION:
        raise DatasetError(f"{path}: schema_version = {version!r}: this reader knows "
                           f"{SCHEMA_VERSION} (generate or import it again)")
    _check_manifest(path, manifest)
    return DatasetInfo(root=root, manifest=manifest)


# The manifest's fields that readers rely on, and those of each file entry in it.
_MANIFEST_FIELDS = {"config": dict, "channels": list, "counts": dict, "runs": dict,
                    "shards": list}
_FILE_FIELDS = {"path": str, "rows": int, "bytes": int, "sha256": str}
_KIND_NAMES = {dict: "a table", list: "a list", str: "a string", int: "an integer"}


def _is_a(value: Any, kind: type) -> bool:
    """isinstance, but a bool is no integer."""
    return isinstance(value, kind) and not isinstance(value, bool)


def _check_manifest(path: Path, manifest: dict) -> None:
    """DatasetError naming the first field of a damaged manifest."""
    def bad(what: str, value: Any, expected: str) -> DatasetError:
        return DatasetError(f"{path}: {what} = {str(value)[:60]}: expected {expected} "
                            "(a damaged manifest: generate or import the dataset again)")

    for key, kind in _MANIFEST_FIELDS.items():
        if not _is_a(manifest.get(key), kind):
            raise bad(key, manifest.get(key), _KIND_NAMES[kind])
    if not all(isinstance(c, str) for c in manifest["channels"]):
        raise bad("channels", manifest["channels"], "a list of column names")
    if not manifest["shards"]:
        raise bad("shards", [], "at least one shard")
    for key, kind in (("runs", int), ("records", int), ("shards", int), ("split", dict)):
        if not _is_a(manifest["counts"].get(key), kind):
            raise bad(f"counts.{key}", manifest["counts"].get(key), _KIND_NAMES[kind])
    for key in ("source", "package_version"):
        if not _is_a(manifest.get(key), str):
            raise bad(key, manifest.get(key), _KIND_NAMES[str])
    entries = [("runs", manifest["runs"])] + [(f"shards[{i}]", e)
                                              for i, e in enumerate(manifest["shards"])]
    for where, entry in entries:
        if not isinstance(entry, dict):
            raise bad(where, entry, "a table of " + ", ".join(_FILE_FIELDS))
        for key, kind in _FILE_FIELDS.items():
            if not _is_a(entry.get(key), kind):
                raise bad(f"{where}.{key}", entry.get(key), _KIND_NAMES[kind])
        file = Path(entry["path"])
        if file.is_absolute() or ".." in file.parts:
            raise bad(f"{where}.path", entry["path"], "a path inside the dataset folder")


def read_records(root: str | Path, split: str | None = None, columns: list[str] | None = None,
                 filters: Any = None) -> pd.DataFrame:
    """The records of a dataset as a DataFrame (metadata columns unless ``columns``
    names channels); split and filters select rows."""
    return open_dataset(root).read(columns=columns, filters=filters, split=split)


def read_runs(root: str | Path) -> pd.DataFrame:
    """runs.parquet of a dataset: one row per run."""
    return open_dataset(root).runs()


def channel_names(root: str | Path) -> list[str]:
    """The channel columns of a dataset, in order."""
    return open_dataset(root).channels


def verify(root: str | Path) -> list[str]:
    """Check checksums, row counts, schema and splits; a list of problems, one line
    each, naming the file (empty when the dataset is sound)."""
    data = open_dataset(root)
    problems = []
    runs = data.manifest["runs"]
    problems += _check_file(data.root, runs["path"], runs["sha256"], runs["rows"], None)
    expected = data.schema
    readable = []
    for shard in data.manifest["shards"]:
        found = _check_file(data.root, shard["path"], shard["sha256"], shard["rows"], expected)
        problems += found
        if not found:
            readable.append(data.root / shard["path"])
    listed = {Path(shard["path"]) for shard in data.manifest["shards"]}
    problems += [f"{path.relative_to(data.root)}: not in {MANIFEST} (no reader reads it)"
                 for path in sorted((data.root / RECORDS_DIR).glob("*.parquet"))
                 if path.relative_to(data.root) not in listed]
    if readable and not problems:
        meta = ds.dataset([str(p) for p in readable], format="parquet").to_table(
            columns=["record_id", "run_id", "split"]).to_pandas()
        total = data.manifest["counts"]["records"]
        if len(meta) != total:
            problems.append(f"{MANIFEST}: counts.records = {total}, the shards hold {len(meta)}")
        twice = meta["record_id"][meta["record_id"].duplicated()]
        if len(twice):
            problems.append(f"record_id {twice.iloc[0]!r} appears twice")
        splits = meta.groupby("run_id")["split"].nunique()
        if (splits > 1).any():
            problems.append(f"run {splits[splits > 1].index[0]!r} is in two splits")
    return problems


def _check_file(root: Path, name: str, sha256: str, rows: int,
                schema: pa.Schema | None) -> list[str]:
    path = root / name
    if not path.is_file():
        return [f"{name}: missing"]
    if sha256_file(path) != sha256:
        return [f"{name}: sha256 mismatch (corrupt or truncated)"]
    try:
        meta = pq.read_metadata(path)
        got = pq.read_schema(path)
    except (OSError, pa.ArrowException) as err:
        return [f"{name}: not a readable Parquet file ({err})"]
    if meta.num_rows != rows:
        return [f"{name}: {meta.num_rows} rows, the manifest says {rows}"]
    if schema is not None and not got.equals(schema, check_metadata=True):
        return [f"{name}: schema differs from the record schema"]
    return []


def _value_counts(values: pd.Series, bin_width: float | None = None, unit: str = "") -> list[str]:
    """``value: count`` lines; numbers binned by ``bin_width`` when there are many."""
    binned = bin_width is not None and values.nunique() > 12
    if binned:
        values = np.floor(values / bin_width) * bin_width
    counts = values.value_counts().sort_index()
    if binned:
        return [f"  [{k:g}, {k + bin_width:g}){unit}: {v}" for k, v in counts.items()]
    return [f"  {k:g}{unit}: {v}" if unit else f"  {k}: {v}" for k, v in counts.items()]


def describe(root: str | Path) -> str:
    """A text summary: counts per class, location, severity, speed, SNR and split,
    size on disk and the schema."""
    data = open_dataset(root)
    meta = data.read(columns=["run_id", "split", "fault_type", "fault_location", "fault_width_mm",
                              "fault_depth_mm", "hp_speed_hz", "snr_db", "noise_kind"])
    counts = data.manifest["counts"]
    size = sum(p.stat().st_size for p in data.root.rglob("*") if p.is_file())
    faulted = meta[meta["fault_type"] != "normal"]
    severity = (faulted["fault_type"] + " " + faulted["fault_width_mm"].map("{:g}".format) + " x "
                + faulted["fault_depth_mm"].map("{:g}".format) + " mm")
    snr = pd.Series(["clean" if kind == "none" else f"{kind} {value:+g} dB"
                     for kind, value in zip(meta["noise_kind"], meta["snr_db"])], dtype=object)
    lines = [f"dataset {data.root} (schema {data.manifest['schema_version']}, "
             f"{data.manifest['source']}, rotorbench {data.manifest['package_version']}, "
             f"seed {data.manifest['seed']})",
             f"{counts['runs']} runs, {counts['records']} records, {counts['shards']} shards, "
             f"{size / 1e6:.1f} MB on disk",
             "records per split:", *_value_counts(meta["split"]),
             "records per class:", *_value_counts(meta["fault_type"]),
             "records per location:", *_value_counts(meta["fault_location"]),
             "faulted records per severity (width x depth):", *_value_counts(severity),
             "records per HP speed:", *_value_counts(meta["hp_speed_hz"], 10.0, " Hz"),
             "records per noise level:", *_value_counts(snr),
             "runs per split:", *_value_counts(meta.drop_duplicates("run_id")["split"]),
             "schema:", *(f"  {f.name}: {f.type}"
                          + (f" [{UNIT}]" if f.name in data.channels else "")
                          for f in data.schema)]
    return "\n".join(lines)
