"""The journal of a dataset being written shard by shard (``journal.jsonl``): a header
(what is being written) and one line per shard written, with its sha256. A writer
killed half-way leaves it behind; :func:`recover` keeps the shards it vouches for and
removes every other file under records/, so that the writing resumes where it stopped.
An overwrite sets the dataset it replaces aside (:func:`set_aside`, in ``.previous``)
until the new one is complete, or puts it back (:func:`restore_previous`).
"""
from __future__ import annotations

import json
import os
from pathlib import Path
import shutil

from ..reading import MAX_JSON_BYTES, parse_json, regular_size
from .errors import DatasetError, first_line
from .files import clear_output_dir, sha256_file, write_atomic
from .schema import JOURNAL, MANIFEST, PREVIOUS, RECORDS_DIR, TMP_SUFFIX, shard_name


class JournalError(DatasetError):
    """A journal or a dataset that cannot be resumed, in one line naming the file."""


_ENTRY_FIELDS = {"index": int, "path": str, "rows": int, "bytes": int, "sha256": str}


def damaged(path: Path, what: str) -> JournalError:
    return JournalError(f"{path}: {what}; it cannot be resumed: run again with --overwrite "
                           "to start the generation anew")


# A line is a JSON document (the header holds the sweep config, as the manifest does;
# a shard's line its runs' added columns), and a shard a line: a sweep of MAX_RUNS
# (1e5) runs has at most as many shards.
MAX_LINE_BYTES = MAX_JSON_BYTES
MAX_LINES = 1_000_000
MAX_BYTES = 1 << 30


def read(root: Path) -> tuple[dict, list[dict]]:
    """The journal's header and its complete shard lines (a torn last line, cut by a
    kill, is dropped), read line by line: at most MAX_LINES lines of MAX_LINE_BYTES,
    MAX_BYTES in all. JournalError naming whatever else is damaged."""
    path = root / JOURNAL
    entries, header = [], None
    try:
        regular_size(path, MAX_BYTES)
        with open(path, "rb") as f:
            for number, line in enumerate(iter(lambda: f.readline(MAX_LINE_BYTES + 1), b""),
                                          start=1):
                if len(line) > MAX_LINE_BYTES:
                    raise damaged(path, f"line {number} is longer than {MAX_LINE_BYTES} bytes")
                if number > MAX_LINES:
                    raise damaged(path, f"more than {MAX_LINES} lines (a shard a line)")
                if header is None:
                    header = _json_line(path, line, 1)
                    if not isinstance(header, dict):
                        raise damaged(path, "line 1 is not the generation's header")
                    continue
                try:
                    entry = parse_json(line)
                except ValueError:
                    if not line.endswith(b"\n"):
                        break           # the last line, cut by a kill
                    raise damaged(path, f"line {number} is not JSON") from None
                entries.append(_checked_entry(path, number, entry, line))
    except (OSError, ValueError) as err:      # not a regular file, too large, unreadable
        raise damaged(path, f"unreadable ({first_line(err)})") from None
    if header is None:
        raise damaged(path, "line 1 is not JSON")
    return header, entries


def _checked_entry(path: Path, number: int, entry, line: bytes) -> dict:
    """A shard line's entry, JournalError unless it names a shard of the dataset."""
    if not (isinstance(entry, dict) and all(
            isinstance(entry.get(k), t) and not isinstance(entry.get(k), bool)
            for k, t in _ENTRY_FIELDS.items())
            and entry["index"] >= 0 and entry["path"] == shard_name(entry["index"])):
        raise damaged(path, f"line {number} is not a shard of the dataset "
                             f"({line[:80].decode('utf-8', 'replace').rstrip()})")
    return entry


def _json_line(path: Path, text: bytes, number: int):
    try:
        return parse_json(text)
    except ValueError:
        raise damaged(path, f"line {number} is not JSON") from None


def recover(root: Path, entries: list[dict]) -> dict[int, dict]:
    """Shards of the journal that are intact on disk; every other file under
    records/ (temporary, unjournaled or damaged) is removed. Nothing outside the
    folder is read or removed: a link is no shard, and it is the link that goes."""
    records = root / RECORDS_DIR
    if records.is_symlink():
        raise damaged(records, "a symbolic link, not the dataset's own folder")
    done = {}
    for entry in entries:
        path = root / entry["path"]
        if path.is_file() and not path.is_symlink() and sha256_file(path) == entry["sha256"]:
            done[entry["index"]] = entry
    keep = {root / e["path"] for e in done.values()}
    for path in [*records.glob("*"), *root.glob("*" + TMP_SUFFIX)]:
        if (path.is_file() or path.is_symlink()) and path not in keep:
            path.unlink()
    return done


def append(root: Path, entry: dict) -> None:
    with open(root / JOURNAL, "a") as f:
        f.write(json.dumps(entry, sort_keys=True) + "\n")
        f.flush()
        os.fsync(f.fileno())


def start(root: Path, header: dict, done: dict[int, dict]) -> None:
    """(Re)write the journal with its header and the intact shards."""
    # The header keeps the config in its file order: a resume without the config
    # rebuilds runs.parquet from it, columns in the same order.
    lines = [json.dumps(header)] + [
        json.dumps(done[i], sort_keys=True) for i in sorted(done)]
    write_atomic(root / JOURNAL, ("\n".join(lines) + "\n").encode())


def set_aside(root: Path) -> None:
    """Ready root for a new generation. A complete dataset there moves into
    root/.previous, which stays until the new one is complete or
    :func:`restore_previous` puts it back; an unfinished generation is removed."""
    previous = root / PREVIOUS
    if (root / MANIFEST).is_file():
        shutil.rmtree(previous, ignore_errors=True)
        previous.mkdir()
        for child in list(root.iterdir()):
            if child != previous:
                child.rename(previous / child.name)
    clear_output_dir(root, keep=(PREVIOUS,))


def restore_previous(root: Path) -> None:
    """Undo :func:`set_aside`: the unfinished generation goes, the dataset set aside
    in root/.previous (if any) comes back."""
    previous = root / PREVIOUS
    if not previous.is_dir():
        return
    clear_output_dir(root, keep=(PREVIOUS,))
    for child in list(previous.iterdir()):
        child.rename(root / child.name)
    previous.rmdir()




def finish(root: Path) -> None:
    """The dataset is complete: its journal goes, and the dataset it replaced."""
    (root / JOURNAL).unlink()
    shutil.rmtree(root / PREVIOUS, ignore_errors=True)
