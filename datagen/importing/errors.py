"""The importer's errors: a malformed label table (the command's exit 2) and a
recording that cannot be imported as the table describes it (exit 1)."""
from __future__ import annotations

from ..config import ConfigError
from ..dataset import DatasetError


class TableError(ConfigError):
    """A malformed label table, in one line naming the table, the row and the key."""


class RecordingError(DatasetError):
    """A recording that cannot be imported, in one line naming the row and the file."""
