"""The errors of the diagnostics, each described in one line."""
from __future__ import annotations


class DiagnosticsError(Exception):
    """A problem the diagnostics report in one line (the CLI exits 1)."""


class ArgumentError(DiagnosticsError, ValueError):
    """A bad argument, window option or method parameter, found before any work
    starts (the CLI exits 2)."""


class MethodError(DiagnosticsError):
    """A run folder, or a method applied to data it cannot use."""


class WindowError(DiagnosticsError):
    """Records that cannot be cut into the windows asked for (too short, a rate they
    cannot be resampled to, a channel they lack)."""


class DiagnosticsWarning(UserWarning):
    """Legal but probably not meant (the CLI prints it as one line on stderr)."""


class AlarmWarning(DiagnosticsWarning):
    """Too few healthy validation windows for the false-alarm rate and confidence
    asked (diagnostics.methods.alarm)."""
