"""The command-line runner of both packages' CLIs: parse, run, and turn every
expected failure into one line on stderr with its exit code."""
from __future__ import annotations

import argparse
import math
import os
from pathlib import Path
import signal
import sys
import threading

from ..dataset.errors import first_line
from ..validation import ConfigError

EXIT_USAGE, EXIT_FAILURE, EXIT_INTERRUPTED, EXIT_TERMINATED = 2, 1, 130, 143
EXIT_BROKEN_PIPE = 141     # 128 + SIGPIPE


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (argparse prints its usage first),
    naming the command and pointing to --help; exit 2. Its subcommands' parsers are
    of this class too."""

    def error(self, message: str):
        message = shown(message.replace("\r", "\\r").replace("\n", "\\n"), 300)
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


class Terminated(BaseException):
    """SIGTERM, raised in the main thread so that the work stops as on Ctrl-C: the
    worker processes are shut down and what is written stays consistent."""


PLOT_SUFFIXES = (".png", ".pdf", ".svg")


def check_writable(option: str, path: Path, what: str) -> None:
    """A file the command will write: not a folder, in a folder it may write in."""
    if path.is_dir():
        raise ConfigError(f"{option} {path}: a folder; give the {what}'s file name")
    folder = next(p for p in Path(os.path.abspath(path)).parents if p.exists())
    if not (folder.is_dir() and os.access(folder, os.W_OK | os.X_OK)):
        raise ConfigError(f"{option} {path}: {folder} cannot be written in")


def check_figure(option: str, path: str, out: str | None = None) -> None:
    """A figure the command will write (:func:`check_writable`), its suffix one of
    PLOT_SUFFIXES, and not the file ``out`` names (the command's other output)."""
    check_writable(option, Path(path), "figure")
    if Path(path).suffix.lower() not in PLOT_SUFFIXES:
        raise ConfigError(f"{option} {path}: expected a file ending in " + ", ".join(PLOT_SUFFIXES))
    if out and os.path.abspath(path) == os.path.abspath(out):
        raise ConfigError(f"{option} {path}: the same file as --out")


def positive_int(text: str) -> int:
    """An argparse type: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text[:40]!r}: expected an integer >= 1") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text}: expected an integer >= 1")
    return value


def seed_number(text: str) -> int:
    """An argparse type: a seed, an integer >= 0."""
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text[:40]!r}: expected an integer >= 0")
    return value


def positive_seconds(text: str) -> float:
    """An argparse type: a positive, finite number of seconds."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{text[:40]!r}: expected a positive number of "
                                         "seconds")
    return value


def add_execution_arguments(parser: argparse.ArgumentParser) -> None:
    """--workers, --scheduler and --connect-timeout: where a command's jobs run
    (datagen.generation.executors)."""
    parser.add_argument("--workers", type=positive_int, default=None, metavar="N",
                        help="local worker processes (default: every core)")
    parser.add_argument("--scheduler", default=None, metavar="ADDR",
                        help="run on the Dask cluster of this scheduler, e.g. tcp://host:8786")
    parser.add_argument("--connect-timeout", type=positive_seconds, default=5.0, metavar="S",
                        help="seconds to wait for the scheduler (default 5)")


def add_progress_argument(parser: argparse.ArgumentParser) -> None:
    """--no-progress: no progress bar (see :func:`wants_progress`)."""
    parser.add_argument("--no-progress", action="store_true",
                        help="no progress bar (bars are drawn only where stderr is a terminal)")


def wants_progress(args: argparse.Namespace) -> bool:
    """Whether a command draws its progress bars: not turned off by --no-progress, and
    stderr a terminal, so that a log, a pipe or a test's capture stays free of them."""
    return not args.no_progress and sys.stderr.isatty()


MESSAGE_CHARS = 400


def shown(message: str, limit: int = MESSAGE_CHARS) -> str:
    """A message cut to about ``limit`` characters, its head and its tail kept (a value
    echoed whole can be megabytes; what is expected is said at the end)."""
    if len(message) <= limit:
        return message
    return f"{message[:limit // 2]} ... {message[-(limit // 2 - 5):]}"


def _terminate(signum, frame):
    raise Terminated


def _silence_stdout() -> None:
    """stdout onto /dev/null, so that the interpreter's last flush of what is left
    for a reader that has gone says nothing (where stdout is a file descriptor)."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        try:
            os.dup2(devnull, sys.stdout.fileno())
        finally:
            os.close(devnull)
    except (OSError, ValueError):
        pass


def run_command(prog: str, parser: argparse.ArgumentParser, argv: list[str] | None,
                usage_errors: tuple[type[BaseException], ...],
                failures: tuple[type[BaseException], ...]) -> int:
    """Parse ``argv``, run the chosen command (``args.func(args)``), and turn an
    expected failure into one line on stderr: exit 2 for ``usage_errors`` (a bad
    argument or config), 1 for ``failures`` and OSError, 130 for Ctrl-C and 143 for
    SIGTERM. Where the reader of stdout has gone (``datagen info DIR | head -2``),
    the command stops without a word and exits 141, as a Unix tool killed by SIGPIPE."""
    try:
        try:
            return _run(prog, parser, argv, usage_errors, failures)
        finally:
            sys.stdout.flush()      # what is left fails here, not at the interpreter's exit
    except BrokenPipeError:
        _silence_stdout()
        return EXIT_BROKEN_PIPE


def _run(prog: str, parser: argparse.ArgumentParser, argv: list[str] | None,
         usage_errors: tuple[type[BaseException], ...],
         failures: tuple[type[BaseException], ...]) -> int:
    args = parser.parse_args(argv)
    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _terminate) if main_thread else None
    try:
        args.func(args)
    except usage_errors as err:
        print(f"{prog}: error: {shown(first_line(err))}", file=sys.stderr)
        return EXIT_USAGE
    except failures as err:
        print(f"{prog}: error: {shown(first_line(err))}", file=sys.stderr)
        return EXIT_FAILURE
    except BrokenPipeError:
        raise
    except OSError as err:
        where = err.filename or (str(err).splitlines()[0] if str(err) else "")
        why = err.strerror or ("no such file" if isinstance(err, FileNotFoundError)
                               else type(err).__name__)
        print(f"{prog}: error: {shown(f'{where}: {why}')}", file=sys.stderr)
        return EXIT_FAILURE
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Terminated:
        print(f"{prog}: terminated", file=sys.stderr)
        return EXIT_TERMINATED
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, previous)
    return 0
