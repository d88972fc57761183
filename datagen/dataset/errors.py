"""The records layer's error, and the one-line form of any error."""
from __future__ import annotations


class DatasetError(Exception):
    """A problem with a dataset (layout, file, contents), described in one line."""


def first_line(exc: BaseException) -> str:
    """The first line of an exception's message, or its type's name if it has none."""
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__
