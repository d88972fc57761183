"""Exclusive locks on the folders being written: a dataset (generate, resume,
overwrite, import) or a run folder (train, evaluate --out).

The lock is an OS file lock (``filelock``) on ``.NAME.lock`` beside the folder, so
that it survives the folder being moved aside or replaced, and the OS drops it when
its holder dies, however it dies: a stale lock is taken over by the next writer. The
holder's pid and command are written beside it, for the one line a second writer is
refused with.
"""
from __future__ import annotations

from contextlib import contextmanager
import json
import os
from pathlib import Path
import sys
from typing import Iterator

from filelock import FileLock, Timeout

from .errors import DatasetError


class FolderBusy(DatasetError):
    """Another process is writing the folder."""


def _paths(folder: Path) -> tuple[Path, Path]:
    folder = Path(os.path.abspath(folder))
    return folder.parent / f".{folder.name}.lock", folder.parent / f".{folder.name}.lock.json"


@contextmanager
def folder_lock(folder: str | Path, what: str = "written") -> Iterator[None]:
    """Hold the folder's lock for the block; FolderBusy naming the holder (its pid and
    command) if another process holds it."""
    lock_path, holder_path = _paths(Path(folder))
    lock_path.parent.mkdir(parents=True, exist_ok=True)
    lock = FileLock(str(lock_path), timeout=0)
    try:
        lock.acquire()
    except Timeout:
        raise FolderBusy(f"{folder}: being {what} by {_holder(holder_path)}; wait for it to end "
                         "or stop it, then run again") from None
    try:
        holder_path.write_text(json.dumps({"pid": os.getpid(), "command": " ".join(sys.argv)}))
        yield
    finally:
        holder_path.unlink(missing_ok=True)
        lock.release()


def _holder(path: Path) -> str:
    try:
        holder = json.loads(path.read_text())
        return f"pid {int(holder['pid'])} ({str(holder['command'])[:120]})"
    except (OSError, ValueError, KeyError, TypeError):
        return "another process"
