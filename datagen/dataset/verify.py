"""``verify``: checksums, row counts, schema, splits and metadata values of a dataset."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.dataset as ds
import pyarrow.parquet as pq

from .files import sha256_file
from .reader import open_dataset
from .schema import (LAYOUTS, MANIFEST, NOISE_AT_READ, RECORDS_DIR, STORED_NOISE,
                     schema_difference)
from .values import RANGES, VOCABULARY, value_problems

VALUE_COLUMNS = ["record_id", *VOCABULARY, *RANGES, "snr_db"]


def verify(root: str | Path) -> list[str]:
    """Check checksums, row counts, schema, splits and every metadata value (its
    vocabulary or range, datagen.dataset.values); a list of problems, one line each,
    naming the file (empty when the dataset is sound)."""
    data = open_dataset(root)
    problems = listed_twice(data.manifest)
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
            columns=["record_id", "run_id", "split", "fault_type"]).to_pandas()
        problems += count_problems(data.manifest, meta)
        twice = meta["record_id"][meta["record_id"].duplicated()]
        if len(twice):
            problems.append(f"record_id {twice.iloc[0]!r} appears twice")
        splits = meta.groupby("run_id")["split"].nunique()
        if (splits > 1).any():
            problems.append(f"run {splits[splits > 1].index[0]!r} is in two splits")
        for path in readable:
            problems += [f"{path.relative_to(data.root)}: {problem}"
                         for problem in value_problems(pq.read_table(path, columns=VALUE_COLUMNS))]
        problems += _layout_problems(data.manifest, readable, data.channels[0])
    return problems


def _held_signals(shards: list[Path], channel: str) -> pd.DataFrame:
    """One row a record: run_id, clean (noise_kind none) and held (its ``channel``
    signal stored), read batch by batch."""
    run_ids, clean, held = [np.zeros(0, object)], [np.zeros(0, bool)], [np.zeros(0, bool)]
    for batch in ds.dataset([str(p) for p in shards], format="parquet").to_batches(
            columns=["run_id", "noise_kind", channel]):
        run_ids.append(batch["run_id"].to_numpy(zero_copy_only=False))
        clean.append(pc.equal(batch["noise_kind"], "none").to_numpy(zero_copy_only=False))
        held.append(pc.is_valid(batch[channel]).to_numpy(zero_copy_only=False))
    return pd.DataFrame({"run_id": np.concatenate(run_ids), "clean": np.concatenate(clean),
                         "held": np.concatenate(held)})


def _held_layout(frame: pd.DataFrame) -> str | None:
    """The layout the records' signals are held in (frame: _held_signals): noise_at_read
    where every noisy record lacks its signal, stored_noise where every one holds it,
    None where there is no noisy record or they are mixed."""
    noisy = frame.loc[~frame["clean"], "held"]
    if noisy.empty or 0 < noisy.sum() < len(noisy):
        return None
    return STORED_NOISE if noisy.all() else NOISE_AT_READ


def _layout_problems(manifest: dict, shards: list[Path], channel: str) -> list[str]:
    """The manifest's layout is there, is its config's, and is how the shards hold
    their signals: in stored_noise every record holds its signal; in noise_at_read
    every run holds one clean record with its signals, its noisy records none."""
    frame = _held_signals(shards, channel)
    held = _held_layout(frame)
    seen = f" (the shards hold layout {held})" if held else ""
    if "layout" not in manifest:
        return [f"{MANIFEST}: no layout (expected one of {', '.join(LAYOUTS)}){seen}"]
    layout = manifest["layout"]
    stated = ((manifest.get("config") or {}).get("output") or {}).get("layout")
    if stated is not None and stated != layout:
        return [f"{MANIFEST}: layout = {layout}, its config's output.layout = {stated}{seen}"]
    if held is not None and held != layout:
        return [f"{MANIFEST}: layout = {layout}, but the shards hold layout {held}"]
    if layout == STORED_NOISE:
        empty = frame[~frame["held"]]
        return [f"run {empty['run_id'].iloc[0]!r}: a record without its signals "
                f"({len(empty)} records; layout {STORED_NOISE})"] if len(empty) else []
    problems = []
    cleans = frame.groupby("run_id")["clean"].sum()
    if (cleans != 1).any():
        problems.append(f"run {cleans[cleans != 1].index[0]!r}: {int(cleans[cleans != 1].iloc[0])}"
                        " clean records (layout noise_at_read needs one per run)")
    wrong = frame[frame["clean"] != frame["held"]]
    if len(wrong):
        what = "a clean record without" if wrong["clean"].iloc[0] else "a noisy record with"
        problems.append(f"run {wrong['run_id'].iloc[0]!r}: {what} its signals (layout "
                        "noise_at_read)")
    return problems


def listed_twice(manifest: dict) -> list[str]:
    """A problem for each shard the manifest lists more than once."""
    paths = [s["path"] for s in manifest["shards"]]
    return [f"{MANIFEST}: {path} listed {paths.count(path)} times"
            for path in sorted(set(p for p in paths if paths.count(p) > 1))]


def records_problems(manifest: dict, held: int) -> list[str]:
    """The manifest's count of records, unless it is the ``held`` of its shards."""
    listed = manifest["counts"]["records"]
    return [] if listed == held else [f"{MANIFEST}: counts.records = {listed}, the shards "
                                      f"hold {held}"]


def count_problems(manifest: dict, meta) -> list[str]:
    """Where the manifest's counts disagree with the records of its shards (meta: their
    split and fault_type, one row a record)."""
    counts, problems = manifest["counts"], records_problems(manifest, len(meta))
    if counts["shards"] != len(manifest["shards"]):
        problems.append(f"{MANIFEST}: counts.shards = {counts['shards']}, it lists "
                        f"{len(manifest['shards'])}")
    if counts["runs"] != manifest["runs"]["rows"]:
        problems.append(f"{MANIFEST}: counts.runs = {counts['runs']}, runs.parquet holds "
                        f"{manifest['runs']['rows']}")
    for column in ("split", "fault_type"):
        held = {k: int(v) for k, v in meta[column].value_counts().items()}
        if counts.get(column) != held:
            problems.append(f"{MANIFEST}: counts.{column} = {counts.get(column)}, the shards "
                            f"hold {held}")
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
        return [f"{name}: schema differs from the record schema "
                f"({schema_difference(got, schema)})"]
    return []
