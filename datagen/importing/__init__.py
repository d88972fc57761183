"""Import of measured recordings from a label table (CSV or TOML), one row per
recording: which file and which variables or columns hold its channels, the rate,
the unit, the shaft speed (a constant, a speed signal, a tachometer or a profile),
the machine's bearings and the labels.

- :mod:`.table`: the table's keys, declared once, and their validation;
- :mod:`.formats`: the file readers (MATLAB 5 and 7.3, HDF5, .npy/.npz, CSV/text,
  WAV, Parquet), sizes from the headers;
- :mod:`.speed`: a tachometer's pulses or a profile to a speed per sample;
- :mod:`.recording`: one row read and checked; :mod:`.records`: its records;
- :mod:`.importer`: the whole table into a dataset (records layer).
"""
from .errors import RecordingError, TableError
from .importer import NYQUIST_POLICIES, import_rows, import_table
from .recording import MAX_SAMPLES, Recording, read_recording
from .table import Row, check_row, check_rows, raw_rows, read_table

__all__ = ["MAX_SAMPLES", "NYQUIST_POLICIES", "Recording", "RecordingError", "Row",
           "TableError", "check_row", "check_rows", "import_rows", "import_table", "raw_rows",
           "read_recording", "read_table"]
