"""The one reader of datasets: a folder's manifest and its records, as DataFrames,
as Arrow batches, or row group by row group with the records' signals (how the
windows of the diagnostics are cut).

A dataset is a folder written by :mod:`datagen.dataset.writer` (or by ``datagen
generate``), found by its manifest.json; with ``require_manifest=False`` a folder
of ``records/*.parquet`` shards written by another tool reads too, its columns
checked instead (REQUIRED_COLUMNS, channels, the same columns in every shard).
Records are numbered in shard order (files as listed, then row groups, then rows):
a record's index is its position among the records a reader selects. In the
noise_at_read layout every read of signals draws the noisy records' signals
(:mod:`datagen.dataset.noise_at_read`), so callers see the same samples in either
layout.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator, Sequence

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.dataset as ds
import pyarrow.parquet as pq

from ..reading import read_json
from .errors import DatasetError, first_line
from .files import sha256_file
from .noise_at_read import NOISE_COLUMNS, CleanSignals, complete
from .values import check_values
from .schema import (CHANNEL_PREFIX, JOURNAL, LAYOUTS, MANIFEST, NOISE_AT_READ,
                     PARQUET_FORMAT, PER_SAMPLE_COLUMNS, RECORDS_DIR, REQUIRED_COLUMNS, RUNS,
                     SCHEMA_VERSION, SPLITS, STORED_NOISE, record_schema,
                     schema_difference)


def _filter_expression(filters: Any, split: str | Sequence[str] | None) -> pc.Expression | None:
    """A pyarrow expression from an Expression or a {column: value or list} dict,
    and the split(s)."""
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
    names = split_names(split)
    if names is not None:
        term = pc.field("split").isin(list(names))
        expr = term if expr is None else expr & term
    return expr


def split_names(split: str | Sequence[str] | None) -> tuple[str, ...] | None:
    """A split name or names as a tuple (None: every split); DatasetError for another."""
    if split is None:
        return None
    names = (split,) if isinstance(split, str) else tuple(split)
    for name in names:
        if name not in SPLITS:
            raise DatasetError(f"split {name!r}: expected one of " + ", ".join(SPLITS))
    return names


@dataclass(frozen=True)
class RecordUnit:
    """A row group of a shard: its fragment, the index of its first selected record
    and how many it holds."""

    fragment: ds.Fragment
    first: int
    count: int


@dataclass(frozen=True)
class DatasetInfo:
    """An opened dataset: its root, its manifest (None for shards of another tool),
    its record schema and shards, and readers over its records."""

    root: Path
    manifest: dict | None
    schema: pa.Schema
    shard_paths: tuple[Path, ...]
    _units: dict = field(default_factory=dict, compare=False, repr=False)
    # The runs' clean signals, where the noisy records' are drawn at read time.
    _clean: CleanSignals | None = field(default=None, compare=False, repr=False)

    @property
    def layout(self) -> str:
        """How the shards hold the noisy records' signals (schema.LAYOUTS)."""
        return STORED_NOISE if self.manifest is None else self.manifest.get("layout",
                                                                             STORED_NOISE)

    @property
    def channels(self) -> list[str]:
        return [n for n in self.schema.names if n.startswith(CHANNEL_PREFIX)]

    @property
    def scalar_names(self) -> list[str]:
        """Every column but the channels and the per-sample ones (the tachometer):
        one value a record."""
        return [n for n in self.schema.names
                if not n.startswith(CHANNEL_PREFIX) and n not in PER_SAMPLE_COLUMNS]

    def arrow(self) -> ds.Dataset:
        """The records as a pyarrow.dataset.Dataset (the manifest's shards only, a shard
        it lists twice read once)."""
        return ds.dataset([str(p) for p in dict.fromkeys(self.shard_paths)],
                          schema=self.schema, format=PARQUET_FORMAT)

    def batches(self, columns: list[str] | None = None, filters: Any = None,
                split: str | Sequence[str] | None = None,
                batch_size: int = 64) -> Iterator[pa.RecordBatch]:
        """Iterate record batches (at most batch_size rows each), all columns by default.

        filters: a pyarrow.compute Expression or a dict {column: value or list}.
        """
        self._check_columns(columns)
        drawn = self._drawn(columns)
        try:
            for batch in self.arrow().to_batches(columns=self._read_columns(columns, drawn),
                                                 batch_size=batch_size,
                                                 filter=_filter_expression(filters, split)):
                yield self._completed(batch, drawn)
        except (pa.ArrowException, OSError) as exc:
            raise DatasetError(f"{self.root}: cannot read the records ({first_line(exc)}); "
                               "run datagen verify") from None

    def _drawn(self, columns: list[str] | None) -> list[str] | None:
        """The columns asked for when a read of them draws signals (the noise_at_read
        layout and some channel among them), else None."""
        if self._clean is None:
            return None
        wanted = self.schema.names if columns is None else list(columns)
        return wanted if any(n.startswith(CHANNEL_PREFIX) for n in wanted) else None

    def _read_columns(self, columns: list[str] | None, drawn: list[str] | None
                      ) -> list[str] | None:
        """What to read for ``columns``: with signals to draw, also what they are drawn
        from."""
        return columns if drawn is None else drawn + [c for c in NOISE_COLUMNS
                                                      if c not in drawn]

    def _completed(self, batch: pa.RecordBatch, drawn: list[str] | None,
                   where: str | Path | None = None) -> pa.RecordBatch:
        """A read batch, its metadata values checked (datagen.dataset.values), with its
        drawn signals, the columns asked for only."""
        check_values(batch, str(where or self.root))
        return batch if drawn is None else complete(batch, self._clean).select(drawn)

    def read(self, columns: list[str] | None = None, filters: Any = None,
             split: str | Sequence[str] | None = None) -> pd.DataFrame:
        """Records as a DataFrame; the metadata columns only, unless ``columns`` names
        channels (they come as float32 numpy arrays)."""
        columns = self.scalar_names if columns is None else columns
        self._check_columns(columns)
        drawn = self._drawn(columns)
        try:
            table = self.arrow().to_table(columns=self._read_columns(columns, drawn),
                                          filter=_filter_expression(filters, split))
        except (pa.ArrowException, OSError) as exc:
            raise DatasetError(f"{self.root}: cannot read the records ({first_line(exc)}); "
                               "run datagen verify") from None
        if drawn is None:
            check_values(table, str(self.root))
        else:
            table = pa.Table.from_batches([self._completed(b, drawn) for b in table.to_batches()],
                                          schema=pa.schema([self.schema.field(n) for n in drawn]))
        return table.to_pandas()

    def runs(self) -> pd.DataFrame:
        """runs.parquet: one row per run."""
        return pd.read_parquet(self.root / RUNS)

    def units(self, split: str | Sequence[str] | None = None) -> list[RecordUnit]:
        """The row groups holding records of ``split`` (None: every split), in record
        order; DatasetError when none does."""
        names = split_names(split)
        if names not in self._units:
            self._units[names] = self._list_units(names)
        return self._units[names]

    def check_shards(self, digests: bool = False) -> None:
        """DatasetError unless the manifest's shards are the folder's (shard_problems);
        with ``digests``, also unless each shard's bytes have the sha256 the manifest
        lists (what train and evaluate check before they use a shard)."""
        problems = self.shard_problems()
        if digests and not problems and self.manifest is not None:
            problems = [f"{path}: sha256 mismatch with {MANIFEST} (corrupt, truncated or "
                        "edited)" for path, shard in zip(self.shard_paths, self.manifest["shards"])
                        if not _digest_matches(path, shard["sha256"])]
        if problems:
            more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
            raise DatasetError(f"{self.root}: its manifest and its shards disagree: "
                               f"{problems[0]}{more}; run datagen verify")

    def shard_problems(self) -> list[str]:
        """Where the manifest's shards are not the folder's: a shard listed twice,
        missing, of other rows or columns (channels) than the manifest gives, a shard
        there but not listed, a count of records that is not their sum. Reads the
        files' footers only (``datagen verify`` checks their bytes)."""
        if self.manifest is None:
            return []
        from .verify import listed_twice, records_problems
        problems = listed_twice(self.manifest)
        listed = {self.root / s["path"] for s in self.manifest["shards"]}
        problems += [f"{path.relative_to(self.root)}: not in {MANIFEST}"
                     for path in sorted((self.root / RECORDS_DIR).glob("*.parquet"))
                     if path not in listed]
        differ: dict[str, list[Path]] = {}      # how their columns differ -> the shards
        for shard in self.manifest["shards"]:
            path = self.root / shard["path"]
            if not path.is_file():
                problems.append(f"{path}: listed in {MANIFEST} but missing")
                continue
            try:
                rows, schema = pq.read_metadata(path).num_rows, pq.read_schema(path)
            except (OSError, pa.ArrowException) as exc:
                problems.append(f"{path}: cannot read the shard: {first_line(exc)}")
                continue
            if rows != shard["rows"]:
                problems.append(f"{path}: {rows} records, {MANIFEST} says {shard['rows']}")
            if not schema.equals(self.schema, check_metadata=True):
                alike = differ.setdefault(schema_difference(schema, self.schema), [])
                alike += [] if path in alike else [path]        # a shard listed twice: once
        problems += [f"{_shards_named(paths, len(listed))}: its columns are not those of "
                     f"{MANIFEST} ({difference})" for difference, paths in differ.items()]
        if not problems:
            problems = records_problems(self.manifest, sum(s["rows"]
                                                           for s in self.manifest["shards"]))
        return problems

    def _list_units(self, names: tuple[str, ...] | None) -> list[RecordUnit]:
        if not self._units:             # the first listing of this reader: its bytes too
            self.check_shards(digests=True)
        expr = _filter_expression(None, names)
        units, total = [], 0
        for path in self.shard_paths:
            if not path.is_file():
                raise DatasetError(f"{path}: listed in {MANIFEST} but missing")
            try:
                dataset = ds.dataset(str(path), format=PARQUET_FORMAT)
                # A row group holds one run (datagen.dataset.encode_shard): those of the
                # other splits are left out by their statistics, without reading them.
                fragment = next(iter(dataset.get_fragments()))
                for fragment in fragment.split_by_row_group(filter=expr):
                    # Without a filter, count_rows gives the whole file's rows.
                    count = (fragment.count_rows(filter=expr) if expr is not None
                             else sum(group.num_rows for group in fragment.row_groups))
                    if count:
                        units.append(RecordUnit(fragment, total, count))
                        total += count
            except (pa.ArrowException, OSError) as exc:
                raise DatasetError(f"{path}: cannot read the shard: {first_line(exc)}") from None
        if total == 0:
            what = "records" if names is None else f"records in split {'/'.join(names)}"
            raise DatasetError(f"{self.root}: no {what}")
        if self.manifest is not None and names is not None:
            listed = sum(self.manifest["counts"]["split"].get(name, 0) for name in names)
            if listed != total:
                raise DatasetError(f"{self.root}: its manifest and its shards disagree: "
                                   f"{MANIFEST} counts {listed} records in split "
                                   f"{'/'.join(names)}, the shards {total}; run datagen verify")
        return units

    def unit_batches(self, unit: RecordUnit, columns: list[str],
                     split: str | Sequence[str] | None = None,
                     batch_size: int = 16) -> Iterator[pa.RecordBatch]:
        """The selected records of one row group, ``columns`` only."""
        drawn = self._drawn(columns)
        scanner = ds.Scanner.from_fragment(unit.fragment, schema=self.schema,
                                           columns=self._read_columns(columns, drawn),
                                           filter=_filter_expression(None, split),
                                           batch_size=batch_size)
        try:
            for batch in scanner.to_batches():
                yield self._completed(batch, drawn, unit.fragment.path)
        except (pa.ArrowException, OSError) as exc:
            raise DatasetError(f"{unit.fragment.path}: cannot read the shard: "
                               f"{first_line(exc)}") from None

    def resolve_channels(self, channels: Sequence[str] | None,
                         preference: Sequence[str]) -> tuple[str, ...]:
        """The given channels, checked against the schema, or the first of
        ``preference`` that the dataset has (else its first channel)."""
        available = self.channels
        if channels is None:
            preferred = [c for c in preference if c in available]
            return (preferred[0] if preferred else available[0],)
        for name in channels:
            if name not in available:
                raise DatasetError(f"channel {name!r} is not in {self.root}; available: "
                                   + ", ".join(available))
        return tuple(channels)

    def _check_columns(self, columns: list[str] | None) -> None:
        for name in columns or []:
            if name not in self.schema.names:
                raise DatasetError(f"{self.root}: no column {name!r}; the records have "
                                   + ", ".join(self.schema.names))


def _shards_named(paths: list[Path], listed: int) -> str:
    """The shards of one problem: each of the ``listed``, or the first and a count."""
    if len(paths) == listed > 1:
        return f"every shard ({listed})"
    more = len(paths) - 1
    return str(paths[0]) + (f" and {more} more shard" + "s" * (more > 1) if more else "")


# Shards whose sha256 this process has checked: (path, size, mtime_ns) -> sha256.
_CHECKED: dict[tuple[str, int, int], str] = {}


def _digest_matches(path: Path, sha256: str) -> bool:
    """Whether the file's bytes have this sha256 (hashed once a process for a file of
    the same size and time)."""
    stat = path.stat()
    key = (str(path.resolve()), stat.st_size, stat.st_mtime_ns)
    if key not in _CHECKED:
        _CHECKED[key] = sha256_file(path)
    return _CHECKED[key] == sha256


def record_signals(batch: pa.RecordBatch, channels: Sequence[str]) -> list[np.ndarray]:
    """The (c, n) float32 signal of every row of a batch, each row's channels of one
    length, which must be its n_samples when the batch holds that column."""
    per_channel = []
    for name in channels:
        column = batch.column(name)
        if column.null_count:
            raise DatasetError(f"channel {name!r} has a null signal")
        flat = column.flatten().to_numpy(zero_copy_only=False)
        lengths = pc.list_value_length(column).to_numpy(zero_copy_only=False)
        per_channel.append(np.split(flat, np.cumsum(lengths)[:-1]))
    declared = (batch.column("n_samples").to_numpy(zero_copy_only=False)
                if "n_samples" in batch.schema.names else None)
    out = []
    for row in range(batch.num_rows):
        lengths = {len(per_channel[c][row]) for c in range(len(channels))}
        if len(lengths) != 1 or (declared is not None and lengths != {int(declared[row])}):
            raise DatasetError(f"record {batch.column('record_id')[row].as_py()!r}: channels "
                               "of different lengths, or not of its n_samples")
        out.append(np.stack([per_channel[c][row] for c in range(len(channels))]))
    return out


def open_dataset(root: str | Path, require_manifest: bool = True) -> DatasetInfo:
    """Open a dataset directory: its manifest.json read and checked, or (with
    ``require_manifest`` False and no manifest) its records/*.parquet shards."""
    root = Path(root)
    path = root / MANIFEST
    if not root.is_dir():
        raise DatasetError(f"{root}: no such folder" if not root.exists()
                           else f"{root}: a file, not a dataset folder")
    if not path.is_file():
        if not require_manifest and not (root / JOURNAL).is_file():
            return _foreign_shards(root)
        hint = (" (a generation in progress or interrupted: run datagen generate --resume)"
                if (root / JOURNAL).is_file() else "")
        raise DatasetError(f"{root}: no {MANIFEST}; not a dataset{hint}")
    try:
        manifest = read_json(path)
    except (OSError, ValueError) as err:
        raise DatasetError(f"{path}: cannot read the manifest ({first_line(err)})") from None
    version = manifest.get("schema_version") if isinstance(manifest, dict) else None
    if version != SCHEMA_VERSION:
        raise DatasetError(f"{path}: schema_version = {str(version)[:40]}: this reader knows "
                           f"{SCHEMA_VERSION} (generate or import it again)")
    _check_manifest(path, manifest)
    shards = tuple(root / s["path"] for s in manifest["shards"])
    clean = (CleanSignals(shards, manifest["channels"])
             if manifest.get("layout", STORED_NOISE) == NOISE_AT_READ else None)
    return DatasetInfo(root, manifest, record_schema(manifest["channels"]), shards, _clean=clean)


def _foreign_shards(root: Path) -> DatasetInfo:
    """Shards written by another tool: every records/*.parquet, sorted by name, their
    columns checked."""
    folder = root / RECORDS_DIR
    if not folder.is_dir():
        raise DatasetError(f"{root}: not a dataset (no {MANIFEST}, no {RECORDS_DIR}/ folder)")
    paths = tuple(sorted(folder.glob("*.parquet")))
    if not paths:
        raise DatasetError(f"{folder}: no .parquet shards")
    schema = None
    for path in paths:
        try:
            got = ds.dataset(str(path), format=PARQUET_FORMAT).schema
        except (pa.ArrowException, OSError) as exc:
            raise DatasetError(f"{path}: cannot read the shard: {first_line(exc)}") from None
        if schema is None:
            schema = got
            _check_columns_of(path, schema)
        elif {f.name: f.type for f in got} != {f.name: f.type for f in schema}:
            raise DatasetError(f"{path}: its columns differ from those of {paths[0].name}")
    return DatasetInfo(root, None, schema, paths)


def _check_columns_of(path: Path, schema: pa.Schema) -> None:
    missing = [c for c in REQUIRED_COLUMNS if c not in schema.names]
    if missing:
        raise DatasetError(f"{path}: missing column(s) " + ", ".join(missing))
    if not any(n.startswith(CHANNEL_PREFIX) for n in schema.names):
        raise DatasetError(f"{path}: no channel columns (named {CHANNEL_PREFIX}*)")
    fs_type = schema.field("fs").type
    if not (pa.types.is_floating(fs_type) or pa.types.is_integer(fs_type)):
        raise DatasetError(f"{path}: column fs holds {fs_type}, not sampling rates")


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
    if not manifest["channels"] or not all(isinstance(c, str) and c.startswith(CHANNEL_PREFIX)
                                           for c in manifest["channels"]):
        raise bad("channels", manifest["channels"], f"a list of {CHANNEL_PREFIX}* column names")
    if not manifest["shards"]:
        raise bad("shards", [], "at least one shard")
    for key, kind in (("runs", int), ("records", int), ("shards", int), ("split", dict)):
        if not _is_a(manifest["counts"].get(key), kind):
            raise bad(f"counts.{key}", manifest["counts"].get(key), _KIND_NAMES[kind])
    for key in ("source", "package_version"):
        if not _is_a(manifest.get(key), str):
            raise bad(key, manifest.get(key), _KIND_NAMES[str])
    if manifest.get("layout", STORED_NOISE) not in LAYOUTS:
        raise bad("layout", manifest["layout"], "one of " + ", ".join(LAYOUTS))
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


def read_records(root: str | Path, split: str | Sequence[str] | None = None,
                 columns: list[str] | None = None, filters: Any = None) -> pd.DataFrame:
    """The records of a dataset as a DataFrame (metadata columns unless ``columns``
    names channels); split and filters select rows."""
    return open_dataset(root).read(columns=columns, filters=filters, split=split)


def read_runs(root: str | Path) -> pd.DataFrame:
    """runs.parquet of a dataset: one row per run."""
    return open_dataset(root).runs()


def channel_names(root: str | Path) -> list[str]:
    """The channel columns of a dataset, in order."""
    return open_dataset(root).channels

