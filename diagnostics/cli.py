"""Command line: ``diagnostics train | evaluate | predict | report | demo``.

    diagnostics train DATASET --method {envelope,features-rf,features-linear,cnn} --out RUNDIR
    diagnostics evaluate RUNDIR DATASET [--split test] [--out DIR]
    diagnostics predict RUNDIR DATASET [--split test] [--out FILE.csv]
    diagnostics report RUNDIR... --out report.html
    diagnostics demo [--config SWEEP.toml] [--out data/demo]

A bad argument, a missing or corrupt dataset or run folder ends in one line on
stderr and a non-zero exit: 2 for a bad argument or method parameter (checked before
any work starts), 1 for the rest (among them an option that the dataset's records
cannot meet, such as a window longer than every record).
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path
import shutil
import sys
import time

from datagen.cli import run
from datagen.config import ConfigError, read_toml
from datagen.dataset import DatasetError, first_line, open_dataset

from .evaluation import (EVALUATION_FILE, record_predictions, records_without_window,
                         run_evaluation)
from .methods import (METHODS, METHOD_FILE, Method, MethodError, WindowOptions, load_method,
                      make_method)
from .report import write_report
from .windows import NORMALIZATIONS, SPLITS


def _swap_names(rundir: Path) -> tuple[Path, Path]:
    """Where :func:`_save_run` stages a new run and retires the old one."""
    return rundir.with_name(f".{rundir.name}.new"), rundir.with_name(f".{rundir.name}.old")


def _check_rundir(rundir: Path, overwrite: bool) -> None:
    """Refuse a run folder that training may not replace (it replaces it only once
    the new run is saved, :func:`_save_run`). A run retired by a swap that was killed
    half-way is put back first."""
    if Path.cwd().resolve().is_relative_to(rundir.resolve()):
        raise ConfigError(f"--out {rundir}: the current folder or one above it; train into "
                          "another folder")
    retired = _swap_names(rundir)[1]
    if retired.is_dir() and not rundir.exists():
        retired.rename(rundir)
        print(f"{rundir}: restored from {retired.name}, left by an interrupted training",
              file=sys.stderr)
    if rundir.exists() and not rundir.is_dir():
        raise MethodError(f"{rundir}: a file, not a run folder")
    if rundir.exists() and any(rundir.iterdir()):
        if not overwrite:
            raise MethodError(f"{rundir}: not empty; pass --overwrite to replace it")
        if not (rundir / METHOD_FILE).is_file():
            raise MethodError(f"{rundir}: not empty and not a run folder; not overwriting it")


def _save_run(method, rundir: Path, trained_on: dict) -> None:
    """Save the trained method beside rundir, then swap it in: a run that fails or is
    killed before this point leaves the old run folder as it was."""
    staged, retired = _swap_names(rundir)
    for leftover in (staged, retired):
        shutil.rmtree(leftover, ignore_errors=True)
    try:
        method.save(staged, trained_on)
    except BaseException:
        shutil.rmtree(staged, ignore_errors=True)
        raise
    if rundir.exists():
        rundir.rename(retired)
    staged.rename(rundir)
    shutil.rmtree(retired, ignore_errors=True)


def _check_seed(seed, where: str) -> None:
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2 ** 32:
        raise ConfigError(f"{where} {seed!r}: expected an integer from 0 to 2**32 - 1")


def _train_method(args: argparse.Namespace) -> Method:
    """The untrained method that ``train``'s command line asks for, its parameters and
    window options checked before any work starts: a bad one is a ConfigError (exit 2)
    that names it."""
    params = read_toml(args.config) if args.config else {}
    if args.seed is not None:
        _check_seed(args.seed, "--seed")
        if params.get("seed", args.seed) != args.seed:
            raise ConfigError(f"--seed {args.seed} and {args.config}: seed = "
                              f"{params['seed']!r}: give one of them")
    seed = params.setdefault("seed", 0 if args.seed is None else args.seed)
    _check_seed(seed, f"{args.config}: seed =")
    train = params.get("train")
    if isinstance(train, dict) and train.get("seed", seed) != seed:
        raise ConfigError(f"{args.config}: [train] seed = {train['seed']!r} and seed = {seed!r}: "
                          "give the seed once, at the top level")
    if args.epochs is not None:
        if args.method != "cnn":
            raise ConfigError(f"--epochs: only for the cnn, not {args.method}")
        train = params.setdefault("train", {})
        if not isinstance(train, dict):
            raise ConfigError(f"{args.config}: train = {train!r}: expected a table")
        train["epochs"] = args.epochs
    try:        # nothing here reads records: only the manifest's list of channels
        default = make_method(args.method).options
        options = WindowOptions(
            channels=None if args.channels is None else args.channels.split(","),
            length=default.length if args.length is None else args.length,
            overlap=args.overlap,
            normalization=args.normalization or ("window" if args.method == "cnn" else "none"),
            target_fs=args.target_fs, samples_per_rev=args.samples_per_rev,
            highpass_hz=args.highpass_hz)
        options.check()
        options.require_channels(args.dataset)
        return make_method(args.method, options, params)
    except (DatasetError, ValueError) as err:       # MethodError, CheckpointError among them
        raise ConfigError(first_line(err)) from None


def cmd_train(args: argparse.Namespace) -> None:
    manifest = open_dataset(args.dataset).manifest
    rundir = Path(args.out)
    method = _train_method(args)
    _check_rundir(rundir, args.overwrite)
    start = time.perf_counter()
    summary = method.fit(args.dataset)
    seconds = time.perf_counter() - start
    trained_on = {"dataset": str(Path(args.dataset).resolve()),
                  "dataset_name": manifest.get("config", {}).get("name"),
                  "train_seconds": round(seconds, 2), **summary}
    _save_run(method, rundir, trained_on)
    print(f"{args.method}: trained in {seconds:.1f} s; " + json.dumps(summary))
    print(f"run folder: {rundir}")


def _warn_short_records(n_short: int, split: str, length: int) -> None:
    if n_short:
        print(f"warning: {n_short} {split} record(s) shorter than one window ({length} samples "
              "at the windows' rate) are left out", file=sys.stderr)


def _print_headline(report: dict) -> None:
    o, r = report["windows"]["overall"], report.get("records", {}).get("overall")
    line = (f"{report['method']} on {report['dataset_name']} ({report['split']}): "
            f"window accuracy {o['accuracy']:.4f}, macro-F1 {o['macro_f1']:.4f} "
            f"over {o['n']} windows")
    if r:
        line += f"; record accuracy {r['accuracy']:.4f} over {r['n']} records"
    print(line)
    for row in report["windows"].get("by_snr", []):
        snr = "clean" if row["group"] in (float("inf"), "inf") else f"{row['group']:g} dB"
        print(f"  SNR {snr:>8}: accuracy {row['accuracy']:.4f} (n = {row['n']})")
    for row in report["windows"].get("by_speed", []):
        print(f"  speed {row['group']:>6}: accuracy {row['accuracy']:.4f} (n = {row['n']})")
    alarms = report["alarms"]
    for level in ("windows", "records"):
        a = alarms[level]
        parts = [f"{k.replace('_', ' ')} {v:.3f}" for k, v in a.items() if v is not None]
        if parts:
            print(f"  {level}: " + ", ".join(parts))
    bpfi = report.get("bpfi")
    if bpfi and bpfi.get("n_inner_windows"):
        error = bpfi["median_error_bins"]
        print(f"  BPFI found in {bpfi['found_rate']:.1%} of {bpfi['n_inner_windows']} inner-race "
              "windows; median frequency error "
              + ("n/a" if error is None else f"{error:.2f} bins"))


def _check_evaluation_dir(out: Path, dataset: str, chosen: bool) -> None:
    """An evaluation folder that may be written: not a file, and when it is the
    default one (named after the dataset's folder), not another dataset's."""
    if out.exists() and not out.is_dir():
        raise MethodError(f"{out}: a file, not a folder for the evaluation")
    previous = out / EVALUATION_FILE
    if chosen or not previous.is_file():
        return
    try:
        evaluated = json.loads(previous.read_text()).get("dataset")
    except (OSError, ValueError, AttributeError):
        evaluated = None
    if evaluated != str(Path(dataset).resolve()):
        raise MethodError(f"{out}: holds the evaluation of another dataset ({evaluated}); "
                          "pass --out to choose the folder")


def cmd_evaluate(args: argparse.Namespace) -> None:
    method = load_method(args.rundir)
    name = Path(args.dataset).resolve().name
    out = Path(args.out) if args.out else Path(args.rundir) / f"eval-{name}-{args.split}"
    _check_evaluation_dir(out, args.dataset, chosen=bool(args.out))
    report = run_evaluation(method, Path(args.rundir), Path(args.dataset), args.split, out)
    _print_headline(report)
    _warn_short_records(report["records_without_window"], args.split, method.options.length)
    print(f"metrics: {out / 'metrics.json'}, {out / 'metrics.csv'}; "
          f"per window: {out / 'predictions.csv'}")


def _check_output_file(out: Path, suffix: str) -> None:
    """Refuse, before any work, an output that is a folder or not a ``suffix`` file:
    a mistyped --out must not replace a dataset's or a run's own files."""
    if out.suffix.lower() != suffix:
        raise ConfigError(f"--out {out}: expected a {suffix} file")
    if out.is_dir():
        raise ConfigError(f"--out {out}: a folder, not a {suffix} file")


def cmd_predict(args: argparse.Namespace) -> None:
    out = Path(args.out) if args.out else Path(args.rundir) / "predictions.csv"
    _check_output_file(out, ".csv")
    method = load_method(args.rundir)
    pred = method.predict(args.dataset, args.split)
    frame = record_predictions(pred)
    _warn_short_records(records_without_window(pred, Path(args.dataset), args.split),
                        args.split, method.options.length)
    out.parent.mkdir(parents=True, exist_ok=True)
    frame.to_csv(out, index=False)
    print(f"{len(frame)} record predictions written to {out}")


def cmd_report(args: argparse.Namespace) -> None:
    _check_output_file(Path(args.out), ".html")
    out = write_report(args.rundirs, args.out)
    print(f"report: {out}")


def cmd_demo(args: argparse.Namespace) -> None:
    """The whole pipeline on a small sweep: generate, train every method, evaluate
    each on the test split, write one report."""
    from datagen.generate import generate

    _check_seed(args.seed, "--seed")
    out = Path(args.out)
    dataset = out / "dataset"
    if out.exists() and not (out.is_dir() and (not any(out.iterdir()) or dataset.is_dir())):
        raise ConfigError(f"--out {out}: not empty and not a demo's folder (no dataset/ in it); "
                          "the demo replaces what it holds, so give it a folder of its own")
    start = time.perf_counter()
    generate(args.config, dataset, overwrite=True)
    print(f"dataset: {dataset} ({time.perf_counter() - start:.1f} s)")
    evaluations = []
    for name in METHODS:
        rundir = out / "runs" / name
        cmd_train(argparse.Namespace(dataset=str(dataset), method=name, out=str(rundir),
                                     channels=None, length=None, overlap=0, normalization=None,
                                     target_fs=None, samples_per_rev=None, highpass_hz=None,
                                     epochs=None, config=None, seed=args.seed,
                                     overwrite=True))
        evaluation = rundir / "eval-test"
        cmd_evaluate(argparse.Namespace(rundir=str(rundir), dataset=str(dataset), split="test",
                                        out=str(evaluation)))
        evaluations.append(evaluation)
    report = write_report(evaluations, out / "report.html")
    print(f"done in {time.perf_counter() - start:.0f} s; report: {report}")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="diagnostics", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    train = sub.add_parser("train", help="fit a method on a dataset's train/val splits")
    train.add_argument("dataset", help="dataset folder (datagen generate or import)")
    train.add_argument("--method", required=True, choices=METHODS)
    train.add_argument("--out", required=True, help="run folder")
    train.add_argument("--channels", help="comma-separated channel columns (default: the "
                                          "dataset's first preferred channel; envelope: "
                                          "both seats' vertical channels)")
    train.add_argument("--length", type=int, help="window length in samples (default 2048; "
                                                  "envelope: the shortest train or val "
                                                  "record, up to 65536)")
    train.add_argument("--overlap", type=int, default=0,
                       help="window overlap in samples (default 0)")
    train.add_argument("--normalization", choices=NORMALIZATIONS,
                       help="default: window for cnn, none otherwise")
    train.add_argument("--target-fs", type=float, help="resample records to this rate (Hz)")
    train.add_argument("--samples-per-rev", type=float,
                       help="order tracking: resample records to this many samples per "
                            "revolution of the HP (tachometer) shaft, instead of --target-fs")
    train.add_argument("--highpass-hz", type=float,
                       help="high-pass records above this frequency (Hz) before windowing")
    train.add_argument("--epochs", type=int, help="cnn: at most this many epochs")
    train.add_argument("--config", help="TOML of method parameters (cnn: a [train] table "
                                        "of diagnostics.cnn.TrainConfig)")
    train.add_argument("--seed", type=int, help="seed of every random choice (default "
                       "the --config's seed, or 0)")
    train.add_argument("--overwrite", action="store_true",
                       help="replace an earlier run in --out, once the new one is saved")
    train.set_defaults(func=cmd_train)

    evaluate = sub.add_parser("evaluate", help="metrics of a trained method on a split")
    evaluate.add_argument("rundir", help="run folder (diagnostics train)")
    evaluate.add_argument("dataset", help="dataset folder")
    evaluate.add_argument("--split", default="test", choices=SPLITS, help="default test")
    evaluate.add_argument("--out", help="output folder (default RUNDIR/eval-<dataset>-<split>)")
    evaluate.set_defaults(func=cmd_evaluate)

    predict = sub.add_parser("predict", help="per-record predictions with scores")
    predict.add_argument("rundir", help="run folder (diagnostics train)")
    predict.add_argument("dataset", help="dataset folder")
    predict.add_argument("--split", default="test", choices=SPLITS, help="default test")
    predict.add_argument("--out", help="CSV file (default RUNDIR/predictions.csv)")
    predict.set_defaults(func=cmd_predict)

    report = sub.add_parser("report", help="one HTML report over evaluations")
    report.add_argument("rundirs", nargs="+",
                        help="run or evaluation folders, or metrics.json files")
    report.add_argument("--out", required=True, help="HTML file")
    report.set_defaults(func=cmd_report)

    demo = sub.add_parser("demo", help="generate a small dataset, train and evaluate every "
                                       "method, write the report")
    demo.add_argument("--config", help="sweep TOML (default: the packaged quick sweep)")
    demo.add_argument("--out", default="data/demo", help="output folder (default data/demo)")
    demo.add_argument("--seed", type=int, default=0, help="default 0")
    demo.set_defaults(func=cmd_demo)
    return parser


def main(argv: list[str] | None = None) -> int:
    # ValueError covers bad method options, SignalError and CheckpointError.
    return run("diagnostics", build_parser(), argv, (DatasetError, ValueError))


if __name__ == "__main__":
    sys.exit(main())
