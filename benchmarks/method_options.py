"""``--options METHOD=FLAGS``, shared by the benches: extra ``diagnostics train``
flags for one method, repeatable."""
from __future__ import annotations

import argparse
import shlex


def add_options_argument(parser: argparse.ArgumentParser, help_text: str) -> None:
    parser.add_argument("--options", action="append", default=[], metavar="METHOD=FLAGS",
                        help=help_text + " (repeatable)")


def method_flags(parser: argparse.ArgumentParser, options: list[str],
                 methods) -> dict[str, list[str]]:
    """{method: its train flags} from the --options values; a usage error (exit 2)
    for a value that is not METHOD=FLAGS with a known method."""
    flags = {}
    for option in options:
        name, sep, text = option.partition("=")
        if not sep or name not in methods:
            parser.error(f"--options {option!r}: expected METHOD=FLAGS with METHOD one of "
                         + ", ".join(methods))
        flags[name] = shlex.split(text)
    return flags
