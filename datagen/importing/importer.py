"""A label table's recordings into a dataset: read and check every row, then write
the records once (datagen.dataset.write_records: atomic, manifest last), so that a
bad row leaves nothing written.

``import_rows(rows, out)`` takes validated rows (datagen.importing.table), and
``import_table(path, out)`` a label table file; both return the dataset's root.
"""
from __future__ import annotations

from pathlib import Path
import statistics
from typing import Sequence

import numpy as np

from ..dataset import check_output_dir, sha256_file, write_records
from ..progress import progress_bar
from .errors import RecordingError
from .recording import MAX_SAMPLES, Recording, read_recording
from .records import nyquist_problem, record_samples, records_of
from .table import Row, check_rows, raw_rows, unused_machines

NYQUIST_POLICIES = ("refuse", "warn")


# A recording whose speed is this many times above (or below) the median of its
# machine's recordings (three or more) is imported with a warning.
SPEED_FACTOR, SPEED_PEERS = 3.0, 3


def common_channels(recordings: list[Recording]) -> tuple[list[str], list[str]]:
    """(the channels every recording has, in first-seen order; those some lack);
    RecordingError when no channel is in every recording."""
    seen = list(dict.fromkeys(name for r in recordings for name in r.channels))
    kept = [c for c in seen if all(c in r.channels for r in recordings)]
    if not kept:
        raise RecordingError("no channel is in every recording ("
                             + "; ".join(f"{r.row.where}: {', '.join(r.channels)}"
                                         for r in recordings[:3])
                             + "): a dataset holds the channels all its records have; name "
                               "the same sensor alike in every row")
    return kept, [c for c in seen if c not in kept]


def speed_warnings(recordings: list[Recording]) -> list[str]:
    """A line for each recording whose mean speed is more than SPEED_FACTOR times
    above or below the median of its machine's recordings, where the machine has
    SPEED_PEERS or more (a speed in the wrong unit, most often: a median of three is
    not moved by one such)."""
    speeds = [float(np.mean(r.speed_hz)) for r in recordings]
    warnings = []
    for recording, speed in zip(recordings, speeds):
        machine = recording.row["machine_id"]
        peers = [s for r, s in zip(recordings, speeds) if r.row["machine_id"] == machine]
        median = statistics.median(peers)
        if len(peers) >= SPEED_PEERS and not median / SPEED_FACTOR <= speed <= median * SPEED_FACTOR:
            warnings.append(f"{recording.row.where}: speed {speed:g} Hz ({60 * speed:g} rpm), "
                            f"{speed / median:.3g} x the median {median:g} Hz of the "
                            f"recordings of machine {machine!r} (is the speed in the right unit?)")
    return warnings


def _entry(recording: Recording, records: list[dict], extra: dict) -> dict:
    """A recording's provenance in the manifest."""
    row = recording.row
    note = {"note": row["note"]} if row["note"] else {}
    return {"recording_id": row["recording_id"], "file": row.relative or Path(row["file"]).name,
            "sha256": recording.sha256, "format": row["format"],
            "variables": recording.variables, "fs_hz": recording.fs_hz,
            "fs_source": recording.fs_source, "speed_source": recording.speed_source,
            "speed_varies": recording.varies,
            "scale_to_m_per_s2": row.scale_to_m_per_s2, "records": len(records),
            "record_samples": record_samples(recording), **note, **extra}


def import_rows(rows: Sequence[Row], out: str | Path, *, config: dict | None = None,
                source: str = "label-table", overwrite: bool = False,
                max_samples: int = MAX_SAMPLES, nyquist: str = "refuse",
                extras: dict[str, dict] | None = None, progress: bool = True,
                warnings: Sequence[str] = ()) -> Path:
    """Write the recordings of ``rows`` as a dataset at ``out``: the channels every
    recording has, records cut as each row says. config: what the manifest's config
    holds besides the recordings; extras: {recording_id: more of its manifest entry}.
    nyquist: "refuse" a recording whose lines up to 3 x BPFI of the faulted bearing
    do not lie below fs/2, or "warn" (the manifest lists the warnings). progress: a
    bar over the recordings as they are read. warnings: the table's own, listed first."""
    out = Path(out)
    check_output_dir(out, overwrite)
    recordings = [read_recording(row, max_samples) for row in
                  progress_bar(rows, show=progress, desc="import", unit="recording")]
    if not recordings:
        raise RecordingError("no recordings to import")
    warnings = list(warnings)
    for recording in recordings:
        problem = nyquist_problem(recording)
        if problem and nyquist == "refuse":
            raise RecordingError(problem + "; --nyquist warn imports it anyway")
        warnings += [problem] if problem else []
    warnings += speed_warnings(recordings)
    channels, dropped = common_channels(recordings)
    per_recording = [records_of(r, channels) for r in recordings]
    extras = extras or {}
    manifest_config = {
        **(config or {}), "source": source, "channels": channels,
        "dropped_channels": dropped, "max_samples": max_samples, "nyquist": nyquist,
        "warnings": warnings,
        "recordings": [_entry(r, records, extras.get(r.row["recording_id"], {}))
                       for r, records in zip(recordings, per_recording)],
    }
    records = [record for group in per_recording for record in group]
    return write_records(out, records, manifest_config, source=source, overwrite=overwrite)


def import_table(path: str | Path, out: str | Path, *, root: str | Path | None = None,
                 **options) -> Path:
    """Import the recordings of a label table (CSV or TOML) into a dataset.

    Every row is read and checked before anything is written, so a bad row leaves
    nothing behind. The keys of a table: docs/measured-data.md (declared in
    :mod:`datagen.importing.table`).

    Parameters
    ----------
    path : str or Path
        The label table, ``.csv`` or ``.toml``: one row per recording.
    out : str or Path
        The dataset's folder (the layout of a generated one).
    root : str or Path, optional
        The folder the table's files are relative to (default: the table's folder).
    **options
        Those of :func:`import_rows`: ``overwrite`` (replace a dataset in ``out``),
        ``max_samples`` (refuse a variable that declares more, before it is read),
        ``nyquist`` (``"refuse"`` or ``"warn"`` for a recording whose faulted
        bearing's lines up to 3 x BPFI do not lie below fs/2), ``progress`` (a bar
        over the recordings on stderr).

    Returns
    -------
    Path
        ``out``, holding the dataset.

    Raises
    ------
    TableError
        A malformed table (a ConfigError: one line naming the table, the row and the
        key with what is allowed).
    RecordingError
        A recording that cannot be imported (a DatasetError: one line naming the row
        and the file).
    """
    path = Path(path)
    raws, top = raw_rows(path)
    rows = check_rows(raws, path.name, Path(root) if root is not None else path.parent)
    config = {"table": path.name, "table_sha256": sha256_file(path),
              **{k: top[k] for k in ("description", "version") if k in top}}
    return import_rows(rows, out, config=config, warnings=unused_machines(top), **options)
