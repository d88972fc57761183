"""Writing a dataset: shards, runs.parquet and the manifest, each file atomically
(a temporary name, then a rename), the manifest last, so that a reader never sees
a half-written dataset."""
from __future__ import annotations

from pathlib import Path
from typing import Iterable

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from .. import __version__
from .errors import DatasetError
from .files import check_output_dir, clear_output_dir, write_atomic, write_json_atomic
from .locks import folder_lock
from .schema import (MANIFEST, METADATA_NAMES, RECORD_LEVEL, RUNS, SCHEMA_VERSION, SPLITS,
                     STORED_NOISE, UNIT, channels_of, encode_shard, record_schema, records_table, shard_name,
                     table_bytes)


def shard_entry(root: Path, index: int, data: bytes, rows: int) -> dict:
    """Write shard ``index`` atomically; its manifest entry."""
    name = shard_name(index)
    return {"index": index, "path": name, "rows": rows, **write_atomic(root / name, data)}


def write_manifest(root: Path, *, source: str, config: dict, seed: int | None,
                   channels: list[str], shards: list[dict], runs: dict,
                   package_version: str = __version__, layout: str = STORED_NOISE,
                   extra: dict | None = None) -> dict:
    """Count the records of ``shards`` and write manifest.json (the last file written).

    layout: how the shards hold the noisy records' signals (schema.LAYOUTS); extra:
    further entries (a sweep's machines, its runs drawn again)."""
    shards = sorted(shards, key=lambda s: s["index"])
    meta = pd.concat([pq.read_table(root / s["path"], columns=["split", "fault_type"]).to_pandas()
                      for s in shards]) if shards else pd.DataFrame(columns=["split", "fault_type"])
    schema = record_schema(channels)
    manifest = {
        "schema_version": SCHEMA_VERSION,
        "source": source,
        "package": "rotorbench",
        "package_version": package_version,
        "layout": layout,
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
        **(extra or {}),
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


# The first columns of runs.parquet, whoever writes it: where the run stands among the
# dataset's runs, its id, its split and its machine; what else a run is described by
# follows (a generated run's swept keys, an imported recording's labels).
RUN_COLUMNS = ("run_index", "run_id", "split", "machine_id")


def write_runs(root: Path, runs: pa.Table) -> dict:
    """Write runs.parquet (one row per run, RUN_COLUMNS first, then the table's other
    columns in its order) atomically; its manifest entry."""
    missing = [c for c in RUN_COLUMNS if c not in runs.column_names]
    if missing:
        raise DatasetError(f"{RUNS}: no column {missing[0]!r}")
    rest = [c for c in runs.column_names if c not in RUN_COLUMNS]
    runs = runs.select([*RUN_COLUMNS, *rest])
    return {"path": RUNS, "rows": runs.num_rows, **write_atomic(root / RUNS, table_bytes(runs))}


def runs_of_records(by_run: dict[str, list[dict]]) -> pa.Table:
    """runs.parquet of imported records: per run, the columns its records share."""
    firsts = [{name: records[0][name] for name in METADATA_NAMES} for records in by_run.values()]
    table = records_table(firsts, []).drop_columns(list(RECORD_LEVEL))
    return table.add_column(0, "run_index", pa.array(range(table.num_rows), pa.int64()))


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
    with folder_lock(root):
        return _write_records_into(root, list(records), config, seed, max_shard_mb, overwrite,
                                   source)


def _write_records_into(root: Path, records: list[dict], config: dict, seed: int | None,
                        max_shard_mb: float, overwrite: bool, source: str) -> Path:
    """write_records' work on root, whose lock the caller holds."""
    check_output_dir(root, overwrite)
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
    runs_table = runs_of_records(by_run)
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
    runs = write_runs(root, runs_table)
    write_manifest(root, source=source, config=config, seed=seed, channels=channels,
                   shards=shards, runs=runs)
    return root


def _write_pending(root: Path, index: int, tables: list[pa.Table]) -> dict:
    return shard_entry(root, index, encode_shard(tables), sum(t.num_rows for t in tables))
