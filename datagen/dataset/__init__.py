"""The records layer: the dataset schema (columns, the class vocabulary, splits, the
typed bearings), the writer, the one reader, ``verify`` and ``info``. Every reader
of a dataset in the project goes through it; it never loads the simulator (numba).

The schema and the layout on disk are described in :mod:`datagen.dataset.schema`.
"""
from . import journal
from .errors import DatasetError, first_line
from .files import (check_output_dir, clear_output_dir, is_dataset_dir, is_empty_dir,
                    sha256_file, write_all_atomic, write_atomic, write_json_atomic)
from .info import describe, redraw_lines
from .locks import FolderBusy, folder_lock
from .reader import (DatasetInfo, RecordUnit, channel_names, open_dataset, read_records,
                     read_runs, record_signals, split_names)
from .schema import (CHANNEL_PREFIX, CLASS_LINES, CLASSES, FAULT_TYPES, JOURNAL, LAYOUTS, MACHINE_BEARINGS, MANIFEST,
                     NOISE_AT_READ, STORED_NOISE,
                     METADATA_COLUMNS, METADATA_NAMES, PARQUET_FORMAT, PER_SAMPLE_COLUMNS, PREVIOUS,
                     RECORD_LEVEL,
                     RECORDS_DIR, REQUIRED_COLUMNS, RUNS, SCHEMA_VERSION, SIGNAL, SPLITS,
                     TMP_SUFFIX, UNIT, channels_of, encode_shard, machine_of, record_schema,
                     records_table, shard_name, signal_column, simulated_record, table_bytes)
from .verify import verify
from .writer import RUN_COLUMNS, shard_entry, write_manifest, write_records, write_runs

__all__ = [
    "CHANNEL_PREFIX", "CLASS_LINES", "CLASSES", "FAULT_TYPES", "DatasetError", "DatasetInfo", "FolderBusy", "folder_lock",
    "JOURNAL", "LAYOUTS", "MACHINE_BEARINGS", "NOISE_AT_READ", "STORED_NOISE",
    "MANIFEST", "METADATA_COLUMNS", "METADATA_NAMES", "PARQUET_FORMAT", "PER_SAMPLE_COLUMNS",
    "PREVIOUS",
    "RECORD_LEVEL", "RECORDS_DIR", "RUN_COLUMNS", "REQUIRED_COLUMNS", "RUNS", "RecordUnit", "SCHEMA_VERSION",
    "SIGNAL", "SPLITS", "TMP_SUFFIX", "UNIT", "channel_names", "channels_of",
    "check_output_dir", "clear_output_dir", "describe", "encode_shard", "first_line",
    "redraw_lines",
    "is_dataset_dir", "is_empty_dir", "journal", "machine_of", "open_dataset", "read_records",
    "read_runs", "record_schema", "record_signals", "records_table", "sha256_file",
    "shard_entry", "shard_name", "signal_column", "simulated_record", "split_names", "table_bytes", "verify",
    "write_all_atomic", "write_atomic", "write_json_atomic", "write_manifest", "write_runs", "write_records",
]
