"""What makes a run folder trustworthy to load: method.json read with its size and
nesting bounded, its classes this package's, its window of the types it was saved
with, and every file the method saved listed with its sha256 (``files``), each
checked before it is parsed, so that a file edited or swapped since the run was saved
is refused with its name.

:func:`file_digests` makes the list when a run is saved; :func:`read_method_info`
reads and checks method.json and the files it lists when a run is loaded;
:func:`relist` records a file a command replaces (trust-pickle).
"""
from __future__ import annotations

import json
from pathlib import Path
import re
from typing import Any

from datagen.dataset import CLASSES, first_line, sha256_file, write_atomic
from datagen.reading import read_json, regular_size

from .errors import MethodError

METHOD_FILE = "method.json"
FILES = "files"
MAX_FILE_BYTES = 4 << 30        # a run's file: a network's weights, a fitted pipeline
_SHA256 = re.compile(r"^[0-9a-f]{64}$")
_TEMPORARY = (".tmp", ".partial")


def file_digests(rundir: Path) -> dict[str, str]:
    """{name: sha256} of the method's files in rundir: every regular file beside
    method.json (no temporary one)."""
    return {path.name: sha256_file(path) for path in sorted(rundir.iterdir())
            if path.is_file() and not path.is_symlink() and path.name != METHOD_FILE
            and not path.name.endswith(_TEMPORARY)}


def _check_listed(path: Path, listed: Any) -> dict[str, str]:
    if not isinstance(listed, dict) or not all(
            isinstance(name, str) and "/" not in name and name not in ("", ".", "..")
            and isinstance(digest, str) and _SHA256.match(digest)
            for name, digest in listed.items()):
        raise MethodError(f"{path}: {FILES} = {str(listed)[:60]}: expected a table of file "
                          "names and their sha256")
    return listed


def check_files(rundir: Path, listed: dict[str, str]) -> None:
    """Every listed file there is the one saved: a regular file of its sha256 (one
    missing is left to the method, which names what it lacks)."""
    for name, digest in listed.items():
        path = rundir / name
        if not path.exists() and not path.is_symlink():
            continue
        if path.is_symlink():
            raise MethodError(f"{path}: a link, where the run saved a file; not followed")
        try:
            regular_size(path, MAX_FILE_BYTES)
        except (OSError, ValueError) as err:
            raise MethodError(f"{path}: {first_line(err)}") from None
        if sha256_file(path) != digest:
            raise MethodError(f"{path}: not the file this run saved (its sha256 differs from "
                              f"the one {METHOD_FILE} lists): edited or replaced since; "
                              "train the run again")


def _check_window(path: Path, window: Any) -> None:
    """The window's fields of the types method.json is written with (WindowSpec checks
    their values): channels a list of names."""
    if not isinstance(window, dict):
        raise MethodError(f"{path}: window = {str(window)[:60]}: expected a table")
    channels = window.get("channels")
    if not (isinstance(channels, list) and channels
            and all(isinstance(c, str) for c in channels)):
        raise MethodError(f"{path}: window.channels = {str(channels)[:60]!s}: expected a "
                          "list of channel names (a trained run names its channels)")


def read_method_info(rundir: Path, version: int) -> dict:
    """method.json of a run folder, checked: its version, keys, classes, window and
    the files it lists; MethodError naming what is wrong."""
    path = rundir / METHOD_FILE
    if not path.is_file():
        raise MethodError(f"{rundir}: no {METHOD_FILE}; not a trained run folder")
    info = read_json_table(path, "a table of method, window, params and fitted")
    if info.get("version") != version:
        raise MethodError(f"{path}: a run of version {str(info.get('version'))[:20]}; this "
                          f"package reads version {version} (train it again)")
    missing = [key for key in ("method", "window", "params", "fitted", FILES)
               if key not in info]
    if missing:
        raise MethodError(f"{path}: no " + ", ".join(missing))
    if not isinstance(info["params"], dict) or not isinstance(info["fitted"], dict):
        raise MethodError(f"{path}: params and fitted must be tables")
    if info.get("classes") != list(CLASSES):
        raise MethodError(f"{path}: classes = {str(info.get('classes'))[:80]}: this package "
                          f"scores {', '.join(CLASSES)}, in that order; a run of other "
                          "classes is not read")
    _check_window(path, info["window"])
    check_files(rundir, _check_listed(path, info[FILES]))
    return info


def require_listed(rundir: Path, info: dict, names: tuple[str, ...]) -> None:
    """Every file a method reads (names) is among those method.json lists: a list cut
    since the run was saved would let an edited file through unchecked."""
    unlisted = [name for name in names if name not in info[FILES]]
    if unlisted:
        raise MethodError(f"{rundir / METHOD_FILE}: {FILES} does not list "
                          f"{', '.join(unlisted)}, which the {info['method']} method reads: "
                          "edited since the run was saved; train the run again")


def read_json_table(path: Path, what: str) -> dict:
    """A JSON file holding a table, read with its size and nesting bounded; MethodError
    naming the file where it is unreadable or not ``what``."""
    try:
        value = read_json(path)
    except (OSError, ValueError) as err:
        raise MethodError(f"{path}: unreadable ({first_line(err)})") from None
    if not isinstance(value, dict):
        raise MethodError(f"{path}: not {what}")
    return value


def relist(rundir: Path, name: str) -> None:
    """Record in method.json (when it lists files) the sha256 of ``name``, a file a
    command wrote in place of the one the run saved."""
    path = rundir / METHOD_FILE
    try:
        info = read_json(path)
    except (OSError, ValueError):
        return                              # no method.json to keep in step
    if isinstance(info, dict) and isinstance(info.get(FILES), dict):
        info[FILES] = {**info[FILES], name: sha256_file(rundir / name)}
        write_atomic(path, (json.dumps(info, indent=2) + "\n").encode())
