"""Command line: ``diagnostics train | evaluate | predict | report | demo``.

    diagnostics train DATASET --method {envelope,features-rf,features-linear,cnn} --out RUNDIR
    diagnostics evaluate RUNDIR DATASET [--split test] [--out DIR]
    diagnostics predict RUNDIR DATASET [--split test] [--out FILE.csv]
    diagnostics report RUNDIR... --out report.html [--realism JSON]
    diagnostics demo [--config SWEEP.toml] [--out data/demo] [--seed N]

Each command is a thin layer on :mod:`diagnostics.api`. A bad argument, a missing
or corrupt dataset or run folder ends in one line on stderr and a non-zero exit: 2
for a bad argument or method parameter (checked before any work starts), 1 for the
rest (among them an option that the dataset's records cannot meet, such as a window
longer than every record).
"""
from __future__ import annotations

import argparse
from contextlib import contextmanager
import json
import os
from pathlib import Path
import sys
import time
import tomllib
import warnings

import datagen
from datagen import ConfigError, run_command
from datagen.cli.runner import (Parser, add_execution_arguments, add_progress_argument,
                                wants_progress)
from datagen.dataset import SPLITS, DatasetError, first_line, open_dataset, write_atomic
from datagen.generation.executors import connect_scheduler
from datagen.reading import read_json
from datagen.validation import declared_fields

from . import api
from .errors import ArgumentError, DiagnosticsError, DiagnosticsWarning, MethodError
from .evaluation.split_report import EVALUATION_FILE, record_predictions
from .methods import METHODS, Method, load_method, method_class
from .methods.base import check_seed
from .report import write_report
from .representations.windows import WindowSpec


def _read_params(path: str | None) -> dict:
    """The method parameters of a --config TOML file."""
    if path is None:
        return {}
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except FileNotFoundError:
        raise ArgumentError(f"--config {path}: no such file") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise ArgumentError(f"--config {path}: not a TOML file ({err})") from None
    except RecursionError:
        raise ArgumentError(f"--config {path}: nested too deeply to be a config") from None


def _train_params(args: argparse.Namespace, kind: type[Method]) -> dict:
    """The parameters train's command line gives: --config's, --seed, --epochs."""
    params = _read_params(args.config)
    if args.seed is not None:
        check_seed("--seed", args.seed)
        if params.get("seed", args.seed) != args.seed:
            raise ArgumentError(f"--seed {args.seed} and {args.config}: seed = "
                                f"{params['seed']!r}: give one of them")
        params["seed"] = args.seed
    seed = params.get("seed", 0)
    train = params.get("train")
    if isinstance(train, dict) and train.get("seed", seed) != seed:
        raise ArgumentError(f"{args.config}: [train] seed = {train['seed']!r} and seed = "
                            f"{seed!r}: give the seed once, at the top level")
    if args.epochs is not None:
        if "train" not in kind.PARAMS:
            raise ArgumentError(f"--epochs: {kind.name} trains no epochs")
        train = params.setdefault("train", {})
        if not isinstance(train, dict):
            raise ArgumentError(f"{args.config}: train = {train!r}: expected a table")
        train["epochs"] = args.epochs
    return params


def _train_method(args: argparse.Namespace) -> Method:
    """The untrained method that ``train``'s command line asks for, its parameters and
    window checked before any work starts: a bad one is an ArgumentError (exit 2)."""
    kind = method_class(args.method)
    params = _train_params(args, kind)
    given = {name: getattr(args, name, None) for name in declared_fields(WindowSpec)}
    window = kind.DEFAULT_WINDOW.replace(**{k: v for k, v in given.items() if v is not None})
    try:
        method = kind(window, **params)
    except ArgumentError as err:
        raise ArgumentError(f"{args.config}: {err}" if args.config else str(err)) from None
    try:        # nothing here reads records: only the manifest's list of channels
        window.require_channels(open_dataset(args.dataset))
    except DiagnosticsError as err:
        raise ArgumentError(str(err)) from None
    return method


@contextmanager
def _execution(args: argparse.Namespace):
    """The workers and the Dask client (or None) that --workers and --scheduler ask
    for, the client closed after the command."""
    client = (connect_scheduler(args.scheduler, args.connect_timeout)
              if getattr(args, "scheduler", None) else None)
    try:
        yield {"workers": getattr(args, "workers", None), "client": client}
    finally:
        if client is not None:
            client.close()


def cmd_train(args: argparse.Namespace) -> None:
    open_dataset(args.dataset)
    method = _train_method(args)
    with _execution(args) as where:
        method = api.train(args.dataset, method.set_execution(**where), args.out,
                           overwrite=args.overwrite, progress=wants_progress(args))
    print(f"{method.name}: trained in {method.trained_on_['train_seconds']:.1f} s; "
          + json.dumps(method.fit_summary_))
    print(f"run folder: {args.out}")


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
    alarm = report.get("alarm")
    if alarm:
        split, val = alarm["splits"][report["split"]], alarm["splits"]["val"]
        here = split["false_alarm_rate"]
        print(f"  alarm ({alarm['false_alarm_rate_asked']:g} false alarms asked, confidence "
              f"{alarm['confidence']:g}): {val['false_alarm_rate']:.1%} of {val['n_healthy']} "
              f"healthy val windows called faulty, "
              + ("no healthy window" if here is None else
                 f"{here:.1%} of {split['n_healthy']}") + f" on {report['split']}")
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
        evaluated = read_json(previous).get("dataset")
    except (OSError, ValueError, AttributeError):
        evaluated = None
    if evaluated != str(Path(dataset).resolve()):
        raise MethodError(f"{out}: holds the evaluation of another dataset ({evaluated}); "
                          "pass --out to choose the folder")


def cmd_evaluate(args: argparse.Namespace) -> dict:
    method = load_method(args.rundir)
    name = Path(args.dataset).resolve().name
    out = Path(args.out) if args.out else Path(args.rundir) / f"eval-{name}-{args.split}"
    _check_evaluation_dir(out, args.dataset, chosen=bool(args.out))
    with _execution(args) as where:
        report = api.evaluate(args.rundir, args.dataset, args.split, out, **where,
                              progress=wants_progress(args))
    _print_headline(report)
    _warn_short_records(report["records_without_window"], args.split, method.window.length)
    print(f"metrics: {out / 'metrics.json'}, {out / 'metrics.csv'}; "
          f"per window: {out / 'predictions.csv'}")
    return report


def _check_output_file(out: Path, suffix: str) -> None:
    """Refuse, before any work, an output that is a folder or not a ``suffix`` file:
    a mistyped --out must not replace a dataset's or a run's own files."""
    if out.suffix.lower() != suffix:
        raise ArgumentError(f"--out {out}: expected a {suffix} file")
    if out.is_dir():
        raise ArgumentError(f"--out {out}: a folder, not a {suffix} file")


def cmd_adapt(args: argparse.Namespace) -> None:
    method = api.adapt(args.rundir, args.dataset, args.out, split=args.split,
                       overwrite=args.overwrite)
    adapted = method.trained_on_["adapted_on"]
    print(f"{method.name}: adapted on {adapted['windows']} unlabeled windows of "
          f"{args.dataset}; run folder: {args.out} (its evaluations report adapted_on)")


def cmd_predict(args: argparse.Namespace) -> None:
    out = Path(args.out) if args.out else Path(args.rundir) / "predictions.csv"
    _check_output_file(out, ".csv")
    method = load_method(args.rundir)
    with _execution(args) as where:
        pred = api.predictions(method, args.dataset, args.split, **where,
                               progress=wants_progress(args))
    frame = record_predictions(pred)
    _warn_short_records(pred.records_without_window, args.split, method.window.length)
    write_atomic(out, frame.to_csv(index=False).encode())
    print(f"{len(frame)} record predictions written to {out}")


def cmd_trust_pickle(args: argparse.Namespace) -> None:
    from .methods.features import trust_pickle
    print(f"converted: {trust_pickle(Path(args.rundir))}")


def cmd_report(args: argparse.Namespace) -> None:
    _check_output_file(Path(args.out), ".html")
    out = write_report(args.rundirs, args.out, realism=args.realism)
    print(f"report: {out}")


DEMO_CONFIG = "demo.toml"
# The methods the demo trains, each at its defaults: the registered ones but the
# line-map network, measured on the population instead (docs/benchmarks.md).
DEMO_METHODS = ("envelope", "features-rf", "features-linear", "cnn")


def cmd_demo(args: argparse.Namespace) -> None:
    """The whole pipeline on a small sweep: generate, train every method, evaluate
    each on the test split, write one report, and say where it all is."""
    check_seed("--seed", args.seed)
    out = Path(args.out)
    dataset = out / "dataset"
    if out.exists() and not (out.is_dir() and (not any(out.iterdir()) or dataset.is_dir())):
        raise ArgumentError(f"--out {out}: not empty and not a demo's folder (no dataset/ in "
                            "it); the demo replaces what it holds, so give it a folder of its "
                            "own")
    start = time.perf_counter()
    config = args.config or datagen.config_dir() / DEMO_CONFIG
    datagen.generate(config, dataset, overwrite=True, seed=args.seed,
                     progress=wants_progress(args))
    print(f"dataset: {dataset} ({time.perf_counter() - start:.1f} s)")
    reports = {}
    common = {"dataset": str(dataset), "workers": None, "scheduler": None,
              "no_progress": args.no_progress}
    for name in DEMO_METHODS:
        rundir = out / "runs" / name
        cmd_train(argparse.Namespace(**common, method=name, out=str(rundir), epochs=None,
                                     config=None, seed=args.seed, overwrite=True))
        reports[name] = cmd_evaluate(argparse.Namespace(**common, rundir=str(rundir),
                                                        split="test",
                                                        out=str(rundir / "eval-test")))
    write_report([out / "runs" / name / "eval-test" for name in reports], out / "report.html")
    _print_demo_summary(reports)
    cnn = out / "runs" / "cnn"
    print("\n".join([
        f"\ndone in {time.perf_counter() - start:.0f} s; the outputs are in {out}:",
        f"  {out / 'report.html'}  every method's figures on one page (open it in a browser)",
        f"  {out / 'runs'}/METHOD  each trained method; its eval-test/metrics.json: the figures",
        f"  {dataset}  the dataset ({Path(config).name}, seed {args.seed})",
        "next: the README's tour runs each step on its own, for instance",
        f"  {_script('diagnostics')} predict {cnn} {dataset} --out {out / 'cnn.csv'}",
        f"  {_script('datagen')} generate configs/default.toml --out data/default   # the "
        "benchmark sweep",
        "and docs/ says what every step and option does"]))


def _script(name: str) -> str:
    """The command ``name`` as this environment installed it, beside its Python
    (``.venv/bin/diagnostics`` from the repository), so that it runs as printed."""
    path = Path(sys.executable).parent / name
    return os.path.relpath(path) if path.is_relative_to(Path.cwd()) else str(path)


def _print_demo_summary(reports: dict[str, dict]) -> None:
    """One line per method: window accuracy, inner-race recall and false alarms
    (healthy windows called faulty) on the test split."""
    def rate(value) -> str:
        return "n/a" if value is None else f"{value:.1%}"

    print("\ntest split, per window:  accuracy  inner-race recall  false alarms")
    for name, report in reports.items():
        alarms, overall = report["alarms"]["windows"], report["windows"]["overall"]
        print(f"  {name:<22}{rate(overall['accuracy']):>8}  "
              f"{rate(alarms['inner_recall']):>17}  "
              f"{rate(alarms['normal_false_alarm_rate']):>12}   ({overall['n']} windows)")


def _comma_list(text: str) -> tuple[str, ...]:
    return tuple(text.split(","))


def add_window_arguments(parser: argparse.ArgumentParser) -> None:
    """One option per WindowSpec field (``--samples-per-rev`` for samples_per_rev), with
    its type, choices and help as the field declares them; an option not given keeps
    the method's own window."""
    for name, spec in declared_fields(WindowSpec).items():
        flag = f"--{name.replace('_', '-')}"
        if spec.kind is bool:
            parser.add_argument(flag, dest=name, action="store_const", const=True,
                                default=None, help=spec.doc)
            continue
        parse = _comma_list if spec.kind is tuple else spec.kind
        parser.add_argument(flag, dest=name, type=parse, choices=spec.choices, default=None,
                            help=spec.doc)


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="diagnostics", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    train = sub.add_parser("train", help="fit a method on a dataset's train/val splits")
    train.add_argument("dataset", help="dataset folder (datagen generate or import)")
    train.add_argument("--method", required=True, choices=list(METHODS))
    train.add_argument("--out", required=True, help="run folder")
    add_window_arguments(train)
    train.add_argument("--epochs", type=int, help="at most this many epochs (the [train] "
                                                  "epochs of a method that has one: cnn, "
                                                  "default 8)")
    train.add_argument("--config", help="TOML of method parameters (cnn: a [train] table "
                                        "of diagnostics.models.wdcnn.TrainConfig)")
    train.add_argument("--seed", type=int, help="seed of every random choice (default "
                       "the --config's seed, or 0)")
    train.add_argument("--overwrite", action="store_true",
                       help="replace an earlier run in --out, once the new one is saved")
    add_execution_arguments(train)
    add_progress_argument(train)
    train.set_defaults(func=cmd_train)

    evaluate = sub.add_parser("evaluate", help="metrics of a trained method on a split")
    evaluate.add_argument("rundir", help="run folder (diagnostics train)")
    evaluate.add_argument("dataset", help="dataset folder")
    evaluate.add_argument("--split", default="test", choices=SPLITS, help="default test")
    evaluate.add_argument("--out", help="output folder (default RUNDIR/eval-<dataset>-<split>)")
    add_execution_arguments(evaluate)
    add_progress_argument(evaluate)
    evaluate.set_defaults(func=cmd_evaluate)

    predict = sub.add_parser("predict", help="per-record predictions with scores")
    predict.add_argument("rundir", help="run folder (diagnostics train)")
    predict.add_argument("dataset", help="dataset folder")
    predict.add_argument("--split", default="test", choices=SPLITS, help="default test")
    predict.add_argument("--out", help="CSV file (default RUNDIR/predictions.csv)")
    add_execution_arguments(predict)
    add_progress_argument(predict)
    predict.set_defaults(func=cmd_predict)

    adapt = sub.add_parser("adapt", help="adapt a trained run to a target machine from its "
                                         "unlabeled windows (cnn: batch-norm statistics)")
    adapt.add_argument("rundir", help="run folder (diagnostics train)")
    adapt.add_argument("dataset", help="the target machine's dataset (labels not read)")
    adapt.add_argument("--split", choices=SPLITS, help="its windows of one split (default all)")
    adapt.add_argument("--out", required=True, help="the adapted run folder")
    adapt.add_argument("--overwrite", action="store_true", help="replace a run in --out")
    adapt.set_defaults(func=cmd_adapt)

    trust = sub.add_parser("trust-pickle",
                           help="convert a feature baseline's pipeline.joblib (a pickle: only "
                                "one you trust) to pipeline.skops")
    trust.add_argument("rundir", help="run folder")
    trust.set_defaults(func=cmd_trust_pickle)

    report = sub.add_parser("report", help="one HTML report over evaluations")
    report.add_argument("rundirs", nargs="+",
                        help="run or evaluation folders, or metrics.json files")
    report.add_argument("--out", required=True, help="HTML file")
    report.add_argument("--realism", metavar="JSON",
                        help="a realism report (datagen compare --out) to show (default: "
                             "any realism.json below the run folders)")
    report.set_defaults(func=cmd_report)

    demo = sub.add_parser("demo", help="generate a small dataset, train and evaluate every "
                                       "method, write the report")
    demo.add_argument("--config", help="sweep TOML (default: the packaged demo sweep, "
                                       "configs/demo.toml)")
    demo.add_argument("--out", default="data/demo", help="output folder (default data/demo)")
    demo.add_argument("--seed", type=int, default=0,
                      help="seed of the sweep's draws and of every method (default 0)")
    add_progress_argument(demo)
    demo.set_defaults(func=cmd_demo)
    return parser


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A warning of the diagnostics as one line on stderr; any other as Python shows it."""
    if issubclass(category, DiagnosticsWarning):
        print(f"diagnostics: warning: {first_line(message)}", file=sys.stderr)
    else:
        _python_show_warning(message, category, filename, lineno, file, line)


_python_show_warning = warnings.showwarning


def main(argv: list[str] | None = None) -> int:
    # ValueError: what a method raises of its own (a training that diverged, ...).
    with warnings.catch_warnings():
        warnings.showwarning = _show_warning
        return run_command("diagnostics", build_parser(), argv, (ArgumentError, ConfigError),
                           (DiagnosticsError, DatasetError, ValueError))


if __name__ == "__main__":
    sys.exit(main())
