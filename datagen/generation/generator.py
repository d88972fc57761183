"""Run a sweep into a dataset: local processes by default, Dask distributed on request.

A job is one shard: a fixed, contiguous block of runs (by run index), each run
simulated once and reused for every noise level. The worker returns the shard's
Parquet bytes; the main process writes them atomically, appends the shard to
``journal.jsonl`` and, when every shard is in, writes runs.parquet's entry and
the manifest, then drops the journal. At most ``2 * workers`` jobs are in flight,
so memory stays bounded whatever the sweep's size. A generation that was killed
resumes from its journal: stray temporary files and shards that the journal does
not vouch for are removed, the missing shards are run again. Shard content
depends only on the config and seed, not on the worker count or the scheduler
(given workers with the same CPU family and library versions).
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
import hashlib
import json
import math
import shutil
from pathlib import Path
from typing import Any, Iterable

import numpy as np
import pyarrow as pa

from .. import __version__
from ..config import ConfigError, config_dir, load_config
from ..dataset import (JOURNAL, MANIFEST, NOISE_AT_READ, SCHEMA_VERSION, STORED_NOISE,
                       DatasetError, check_output_dir, encode_shard, first_line, folder_lock,
                       is_dataset_dir, is_empty_dir, journal, records_table, shard_entry,
                       simulated_record, write_manifest, write_runs)
from ..physics.equilibrium import EquilibriumError
from ..physics.faults import HEALTHY
from ..reading import read_json
from ..physics.model import CHANNELS
from ..physics.noise import noisy_channels
from ..physics.simulation import SimulationDiverged, simulate
from ..progress import progress_bar
from .executors import WorkerDied, available_cores, connect_scheduler, run_jobs
from .sweep import (MAX_RUNS, NoiseLevel, Run, Sweep, SweepSize, check_size, load_sweep, plan,
                    redrawn, runs_per_shard)

# Imported by the workers' forkserver: the kernels compiled once, before the workers fork.
WARM_MODULE = "datagen.generation.warm"
# A journal entry's keys for what its shard's runs add to runs.parquet and for the runs
# of it drawn again.
RUN_COLUMNS_KEY, REDRAWS_KEY = "run_columns", "run_redraws"


class GenerationError(DatasetError):
    """A run failed, or the output directory cannot be used or resumed."""


class RunFailed(GenerationError):
    """A run of the sweep cannot be simulated (it diverges, it has no equilibrium, a
    value is out of range): the same config fails again, so nothing is to resume."""


@dataclass(frozen=True)
class ShardJob:
    """Shard ``index``: its runs and what the sweep stores of them (noise levels,
    layout, channels, each fault's contribution); ``root``: the dataset folder, where
    a local worker writes the shard itself (None: it sends the bytes back, as a Dask
    worker on another machine does); ``redraw``: the sweep a run that cannot be
    simulated is drawn again from (sweep.redrawn), at most ``max_redraws`` times (None:
    such a run fails the generation)."""

    index: int
    runs: tuple[Run, ...]
    noise: tuple[NoiseLevel, ...]
    layout: str = STORED_NOISE
    channels: tuple[str, ...] = tuple(CHANNELS)
    fault_contribution: bool = False
    root: str | None = None
    redraw: Sweep | None = None
    max_redraws: int = 0


@dataclass(frozen=True)
class ShardResult:
    """A finished shard: its index and rows, its bytes (where the worker did not write
    it) or its manifest entry (where it did), per run what runs.parquet adds (the
    fault's contribution), and the runs drawn again (planned run_id -> ``redraws``,
    how many times, and ``rejected``, why)."""

    index: int
    rows: int
    data: bytes | None
    entry: dict | None
    run_columns: dict[str, dict]
    redraws: dict[str, dict] = field(default_factory=dict)


def _failed(run: Run, why: str) -> RunFailed:
    machine = "" if run.machine_id == "nominal" else f", machine {run.machine_id}"
    return RunFailed(f"run {run.index} (run_id {run.run_id}, group {run.group}{machine}): {why}")


def _simulated(run: Run, channels: tuple[str, ...], contribution: bool):
    """The run's result and, with ``contribution`` and a defect, its healthy twin's, simulated
    first: a run whose interference is relative to the healthy machine
    (interference.reference) takes its RMS from the twin."""
    try:
        scenario, twin = run.scenario, None
        if contribution and not scenario.fault.healthy:
            twin = simulate(scenario.replace(fault=replace(scenario.fault, type=HEALTHY)),
                            channels=channels)
        return simulate(scenario, channels=channels,
                        reference_rms=None if twin is None else twin.sensed_rms), twin
    except ConfigError as err:
        raise _failed(run, str(err)) from None


def simulated_run(run: Run, channels: tuple[str, ...], contribution: bool,
                  redraw: Sweep | None = None, max_redraws: int = 0):
    """Simulate ``run`` (and, with ``contribution``, its healthy twin), drawing it again
    from the sweep ``redraw`` (sweep.redrawn) while it has no static equilibrium or
    diverges, at most max_redraws times. Returns the run simulated, its result, the
    twin's channels (or None) and why each earlier draw was rejected; RunFailed when no
    draw can be simulated."""
    rejected: list[str] = []
    while True:
        try:
            result, twin = _simulated(run, channels, contribution)
            return run, result, None if twin is None else twin.channels, rejected
        except (SimulationDiverged, EquilibriumError) as err:
            why = str(err) + ("" if not rejected else f" (after {len(rejected)} redraws)")
            if redraw is None or len(rejected) >= max_redraws:
                raise _failed(run, why) from None
            again = redrawn(redraw, run, len(rejected) + 1)
            if again.run_id == run.run_id:
                raise _failed(run, f"{why}; nothing of the run is drawn at random to draw "
                                   "it again") from None
            rejected.append(str(err))
            run = again


def contribution_columns(channels: Iterable[str]) -> list[str]:
    """runs.parquet's columns of a fault's contribution, in order: the largest, then
    the channels'."""
    return ["fault_contribution_db", *(f"fault_contribution_db_{name}" for name in channels)]


def fault_contribution_db(faulty: dict[str, np.ndarray], healthy: dict[str, np.ndarray] | None
                          ) -> dict[str, float]:
    """How much a fault adds to each channel: 20 log10 of the RMS of (faulty - healthy)
    over the healthy RMS (dB; -inf: nothing, as for a healthy run, ``healthy`` None);
    ``fault_contribution_db``: the largest (contribution_columns)."""
    out = {}
    for name, x in faulty.items():
        ratio = 0.0
        if healthy is not None:
            added = np.asarray(x, dtype=np.float64) - healthy[name]
            ratio = np.sqrt(np.mean(np.square(added)) / np.mean(np.square(healthy[name])))
        out[f"fault_contribution_db_{name}"] = float(20 * np.log10(ratio)) if ratio > 0 \
            else -math.inf
    return {"fault_contribution_db": max(out.values()), **out}


def run_records(run: Run, noise: tuple[NoiseLevel, ...], layout: str = STORED_NOISE,
                channels: tuple[str, ...] = tuple(CHANNELS), contribution: bool = False,
                redraw: Sweep | None = None, max_redraws: int = 0
                ) -> tuple[list[dict], dict, list[str]]:
    """Simulate ``run`` once (:func:`simulated_run`: drawn again while it cannot be, with
    ``redraw``): one record dict per noise level (schema of datagen.dataset), the
    channels asked for; what runs.parquet adds for it (with ``contribution``,
    fault_contribution_db: the run simulated again without its defect); and why each
    rejected draw was (empty: the run as planned).

    The noise is added to the float32 clean signal, so that a reader of the
    noise_at_read layout (whose noisy records hold no signals) draws the same samples.
    """
    run, result, twin, rejected = simulated_run(run, channels, contribution, redraw,
                                                max_redraws)
    extra = fault_contribution_db({name: result.channels[name] for name in channels},
                                  twin) if contribution else {}
    clean = {name: result.channels[name].astype(np.float32) for name in channels}
    records = []
    for level, seed in zip(noise, run.noise_seeds):
        if level.kind == "none":
            signals = clean
        elif layout == NOISE_AT_READ:
            signals = dict.fromkeys(clean)
        else:
            signals = noisy_channels(clean, level.snr_db, level.kind, seed)
        records.append(simulated_record(result.metadata, signals,
                                        record_id=f"{run.run_id}-{level.label}",
                                        run_id=run.run_id, split=run.split,
                                        machine_id=run.machine_id,
                                        snr_db=level.snr_db, noise_kind=level.kind,
                                        noise_seed=seed))
    return records, extra, rejected


def build_shard(job: ShardJob) -> ShardResult:
    """One shard, built in a worker: written there (job.root) or its bytes sent back."""
    tables, run_columns, redraws = [], {}, {}
    for run in job.runs:
        records, extra, rejected = run_records(run, job.noise, job.layout, job.channels,
                                               job.fault_contribution, job.redraw,
                                               job.max_redraws)
        tables.append(records_table(records, list(job.channels)))
        if extra:
            run_columns[run.run_id] = extra
        if rejected:
            redraws[run.run_id] = {"redraws": len(rejected), "rejected": rejected}
    data, rows = encode_shard(tables), sum(t.num_rows for t in tables)
    entry = None if job.root is None else shard_entry(Path(job.root), job.index, data, rows)
    return ShardResult(job.index, rows, data if entry is None else None, entry, run_columns,
                       redraws)


def _build(_, job: ShardJob) -> ShardResult:
    return build_shard(job)


def shard_jobs(sweep: Sweep, runs: list[Run], root: Path | None = None) -> list[ShardJob]:
    """Runs cut into shards of ``runs_per_shard`` consecutive runs; with ``root``, each
    written by its worker there."""
    size = runs_per_shard(sweep, runs, len(sweep.channels))
    redraw = sweep if sweep.runs_on_failure == "redraw" else None
    return [ShardJob(i // size, tuple(runs[i:i + size]), sweep.noise, sweep.layout,
                     sweep.channels, sweep.fault_contribution,
                     None if root is None else str(root), redraw, sweep.runs_max_redraws)
            for i in range(0, len(runs), size)]


def runs_table(runs: list[Run], added: dict[str, dict] | None = None) -> pa.Table:
    """runs.parquet's rows of a sweep: the records layer's RUN_COLUMNS, group,
    realization, then every swept key and every draw, then what the workers added per
    run (``added``: run_id -> columns, NaN for a run without them)."""
    columns = {"run_index": [r.index for r in runs], "run_id": [r.run_id for r in runs],
               "split": [r.split for r in runs], "machine_id": [r.machine_id for r in runs],
               "group": [r.group for r in runs], "realization": [r.realization for r in runs]}
    keys = [k for k in (runs[0].params if runs else ()) if k not in columns]
    columns.update({k: [r.params[k] for r in runs] for k in keys})
    added = added or {}
    extra = list(dict.fromkeys(k for values in added.values() for k in values))
    columns.update({k: [added.get(r.run_id, {}).get(k, math.nan) for r in runs] for k in extra})
    return pa.table(columns)


def plan_digest(sweep: Sweep) -> str:
    """Fingerprint of what a generation produces: its config, seed included."""
    return hashlib.sha256(json.dumps(sweep.tree, sort_keys=True).encode()).hexdigest()


def model_digest() -> str:
    """Fingerprint of the model a run is built on: the packaged defaults and bearing
    catalog (configs/paper.toml) that every sweep's base overrides."""
    return hashlib.sha256(json.dumps(load_config(None).to_tree(), sort_keys=True, default=str)
                          .encode()).hexdigest()


def _resume_state(root: Path, sweep: Sweep | None, config: Any, seed: int | None,
                  layout: str | None) -> tuple[Sweep, list[dict] | None]:
    """The sweep to resume and its journal's shard entries (None: the dataset is
    complete); ``seed``, when given without a config, and ``layout``, when given, must
    be the stored ones (without --layout, the stored layout is kept)."""
    if (root / JOURNAL).is_file():
        header, entries = journal.read(root)
    elif (root / MANIFEST).is_file():
        try:
            header, entries = read_json(root / MANIFEST), None
        except (OSError, ValueError) as err:
            raise journal.damaged(root / MANIFEST, f"unreadable ({first_line(err)})") from None
        if not isinstance(header, dict):
            raise journal.damaged(root / MANIFEST, "not a table")
    else:
        raise GenerationError(f"{root}: no generation to resume (no {JOURNAL} or {MANIFEST})")
    source = root / (JOURNAL if entries is not None else MANIFEST)
    if not isinstance(header.get("config"), dict):
        raise journal.damaged(source, "it holds no config of the generation")
    if header.get("schema_version") != SCHEMA_VERSION:
        raise GenerationError(f"{root}: written with schema version "
                              f"{header.get('schema_version')!r}, this is {SCHEMA_VERSION}; "
                              "use --overwrite")
    digest = model_digest()
    if header.get("model_digest", digest) != digest:
        raise GenerationError(f"{root}: begun with other model defaults (configs/paper.toml or "
                              "its catalog changed since); finish it with the version that "
                              "began it, or use --overwrite")
    try:
        stored = load_sweep(header["config"])
    except ConfigError as err:
        raise journal.damaged(source, f"its config is not valid ({err})") from None
    if layout is not None and layout != stored.layout:
        raise GenerationError(f"{root}: is being generated in layout {stored.layout}, not "
                              f"{layout}; resume without --layout, or use --overwrite")
    if sweep is not None and layout is None and sweep.layout != stored.layout:
        sweep = load_sweep(sweep.tree, layout=stored.layout)
    if sweep is None:
        if seed is not None and seed != stored.seed:
            raise GenerationError(f"{root}: was generated with seed {stored.seed}, not {seed}; "
                                  "resume without --seed, or use --overwrite")
        sweep = stored
    elif plan_digest(sweep) != plan_digest(stored):
        raise GenerationError(f"{root}: was generated from another config or seed than "
                              f"{config}; resume with the same one, or use --overwrite")
    return sweep, entries


def generate(config: str | Path | dict | None, out: str | Path, *, workers: int | None = None,
             scheduler: str | None = None, resume: bool = False, overwrite: bool = False,
             seed: int | None = None, progress: bool = True,
             connect_timeout_s: float = 5.0, max_runs: int = MAX_RUNS,
             layout: str | None = None) -> dict:
    """Generate the dataset of a sweep: simulate every run, add its noise levels and
    write the records as Parquet shards, the manifest last.

    Every check (the config, its size against ``max_runs`` and the free disk, every
    scenario, the output folder, the scheduler) passes before anything is written.
    The same config and seed give the same bytes whatever the workers.

    Parameters
    ----------
    config : str, Path, dict or None
        The sweep: a TOML path or a parsed dict (docs/generate.md); None: the packaged
        quick sweep, or, with ``resume``, the config stored in ``out``.
    out : str or Path
        The dataset's folder.
    workers : int, optional
        Local worker processes (default: every core). A script that uses more than one
        needs the ``if __name__ == "__main__":`` guard.
    scheduler : str, optional
        The address of a Dask scheduler to run the shards on instead.
    resume : bool
        Complete an interrupted generation in ``out`` from its journal.
    overwrite : bool
        Replace a dataset in ``out``; it waits in ``out/.previous`` until the new one is
        complete.
    seed : int, optional
        Replaces the config's seed.
    progress : bool
        A progress bar over the runs, with the time left, on stderr.
    connect_timeout_s : float
        Seconds to wait for the scheduler.
    max_runs : int
        Refuse a sweep of more runs than this.
    layout : {"stored_noise", "noise_at_read"}, optional
        Replaces the config's ``output.layout``.

    Returns
    -------
    dict
        The manifest (manifest.json's content): the config, seed, counts, shards.

    Raises
    ------
    ConfigError
        A bad sweep or scenario, or a sweep over ``max_runs`` (one line naming it).
    GenerationError
        An output folder that cannot be used or resumed, a full disk, a worker lost;
        RunFailed (a subclass) for a run that cannot be simulated.

    Examples
    --------
    >>> import tempfile, datagen
    >>> sweep = {"seed": 1, "base": {"simulation.duration_s": 0.05},
    ...          "sweep": {"grid": {"fault.type": ["normal", "inner"]}},
    ...          "noise": {"kinds": ["white"], "snr_db": [10.0]}}
    >>> manifest = datagen.generate(sweep, tempfile.mkdtemp() + "/tiny", workers=1,
    ...                             progress=False)
    >>> manifest["counts"]["runs"], manifest["counts"]["records"]
    (2, 4)
    """
    root = Path(out)
    if resume and overwrite:
        raise GenerationError("--resume and --overwrite exclude each other")
    if config is None and not (resume and is_dataset_dir(root)):
        config = config_dir() / "quick.toml"
    sweep = None if config is None else load_sweep(config, seed, layout)
    with folder_lock(root):
        return _generate_into(root, sweep, config, seed, resume, overwrite, workers,
                              scheduler, connect_timeout_s, progress, max_runs, layout)


def _check_disk(root: Path, size: SweepSize) -> None:
    """GenerationError when the samples, uncompressed, exceed the free space of the
    disk that will hold root (Parquet compresses them little)."""
    where = root
    while not where.exists():
        where = where.parent
    free = shutil.disk_usage(where).free
    if size.bytes > free:
        raise GenerationError(f"{root}: the sweep makes {size.describe()}; the disk has "
                              f"{free / 1e9:.3g} GB free")


def _generate_into(root: Path, sweep: Sweep | None, config: Any, seed: int | None,
                   resume: bool, overwrite: bool, workers: int | None, scheduler: str | None,
                   connect_timeout_s: float, progress: bool, max_runs: int,
                   layout: str | None) -> dict:
    """generate's work on root, whose lock the caller holds."""
    entries: list[dict] | None = []
    if resume and root.is_dir() and not is_empty_dir(root):
        sweep, entries = _resume_state(root, sweep, config, seed, layout)
        check_size(sweep, max_runs)
    else:
        size = check_size(sweep, max_runs)
        check_output_dir(root, overwrite, hint="--resume to complete a generation or "
                                               "--overwrite to replace the dataset")
        _check_disk(root, size)
    planned = plan(sweep, progress=progress)
    runs = planned.runs
    # Local workers write their shards themselves; Dask workers may run elsewhere.
    jobs = shard_jobs(sweep, runs, None if scheduler else root)
    if entries is None:
        return read_json(root / MANIFEST)
    client = connect_scheduler(scheduler, connect_timeout_s) if scheduler else None
    try:
        done = journal.recover(root, entries) if entries else {}
        if not done:
            journal.set_aside(root)
        journal.start(root, {"config": sweep.tree, "schema_version": SCHEMA_VERSION,
                      "model_digest": model_digest()}, done)
        todo = [job for job in jobs if job.index not in done]
        results = run_jobs(_build, todo, client=client, preload=(__name__, WARM_MODULE),
                           workers=max(1, min(workers or available_cores(), len(todo))))
        _collect(root, results, done, jobs, len(runs), progress)
    except WorkerDied as err:
        raise GenerationError(f"{err}; the finished shards are kept: run again with "
                              "--resume") from None
    except RunFailed:
        # It would fail again on --resume: put back the dataset it was to replace
        # (set aside by this --overwrite, or by the one this run resumes). Anything
        # else (an interrupt, a worker that died) keeps the new one, for --resume.
        journal.restore_previous(root)
        raise
    finally:
        if client is not None:
            client.close()
    runs, added, redrawn_runs = _as_simulated(sweep, runs, done.values())
    runs_entry = write_runs(root, runs_table(runs, added))
    shards = [{k: v for k, v in entry.items() if k not in (RUN_COLUMNS_KEY, REDRAWS_KEY)}
              for entry in done.values()]
    # The drawn machines and their rejected draws, and the runs drawn again.
    extra = {"runs_redrawn": redrawn_runs,
             **({} if planned.machines is None else {"machines": planned.machines})}
    manifest = write_manifest(root, source="datagen generate", config=sweep.tree, seed=sweep.seed,
                              channels=list(sweep.channels), shards=shards, runs=runs_entry,
                              package_version=__version__, layout=sweep.layout, extra=extra)
    journal.finish(root)
    return manifest


def _as_simulated(sweep: Sweep, runs: list[Run], entries: Iterable[dict]
                  ) -> tuple[list[Run], dict[str, dict], dict]:
    """The runs as the shards' journal entries say they were simulated (each redrawn
    run drawn again as many times as its shard's worker did), what runs.parquet adds to
    each (by its run_id: the fault's contribution, ``run_redraws`` and
    ``run_rejected``), and the manifest's ``runs_redrawn``: how many draws were
    rejected and, per run index, why."""
    columns, redraws = {}, {}
    for entry in entries:
        columns.update(entry.get(RUN_COLUMNS_KEY, {}))
        redraws.update(entry.get(REDRAWS_KEY, {}))
    order = contribution_columns(sweep.channels)     # the journal's JSON sorts its keys
    simulated, added = [], {}
    for run in runs:
        info = redraws.get(run.run_id, {"redraws": 0, "rejected": []})
        final = redrawn(sweep, run, info["redraws"]) if info["redraws"] else run
        simulated.append(final)
        contribution = columns.get(run.run_id, {})
        added[final.run_id] = {**{k: contribution[k] for k in order if k in contribution},
                               "run_redraws": info["redraws"],
                               "run_rejected": "; ".join(info["rejected"])}
    by_index = {str(run.index): redraws[run.run_id]["rejected"] for run in runs
                if run.run_id in redraws}
    return simulated, added, {"count": sum(len(v) for v in by_index.values()),
                              "runs": by_index}


def _collect(root: Path, results: Iterable, done: dict[int, dict], jobs: list[ShardJob],
             n_runs: int, progress: bool) -> None:
    """Write each finished shard and journal it, with a progress bar over runs."""
    size = {job.index: len(job.runs) for job in jobs}
    with progress_bar(total=n_runs, initial=sum(size[i] for i in done), unit="run",
                      desc="generate", show=progress) as bar:
        for result in results:
            entry = result.entry or shard_entry(root, result.index, result.data, result.rows)
            if result.run_columns:
                entry = {**entry, RUN_COLUMNS_KEY: result.run_columns}
            if result.redraws:
                entry = {**entry, REDRAWS_KEY: result.redraws}
            journal.append(root, entry)
            done[result.index] = entry
            bar.update(size[result.index])
