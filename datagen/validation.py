"""One way to declare and check a value, for every key of both packages: a scenario's
config, a sweep's, a label table's row, a method's parameters and a window's options.

A :class:`Field` declares a key's type and its allowed values (an inclusive range,
a set of choices, or a check of its own); :func:`check_value` returns the value,
coerced, or raises an error whose one line names the key, the value and what is
allowed. Each package raises its own error class through it (``error=``).
"""
from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass
import math
from typing import Any, Callable, Iterable

import numpy as np

MISSING = object()      # a Field without a default: the key must be given

# The range of each quantity that keys of both packages take (inclusive), declared
# once: a config's, a sweep's, a label table's and a dataset's column read them here.
RATE_HZ = (1.0, 1e8)                # a record's sampling rate, measured or simulated
SIMULATED_RATE_HZ = (1e3, 1e6)      # the rates the simulator records at (within RATE_HZ)
SNR_DB = (-60.0, 120.0)             # a noisy record's signal-to-noise ratio
PHASE_DEG = (-360.0, 360.0)         # an angle: a fault's, a cage's, an unbalance's
SEED = (0, 2 ** 63 - 1)             # a seed of random draws


class ConfigError(ValueError):
    """A configuration problem, described in one line that names the key (a line break
    in a key or value it quotes is shown as \\n)."""

    def __str__(self) -> str:
        return super().__str__().replace("\r", "\\r").replace("\n", "\\n")


_NAMES = {float: "a number", int: "an integer", str: "a string"}


@dataclass(frozen=True)
class Field:
    """One key.

    kind: its Python type (float accepts an integer; bool is no number); low, high: an
    inclusive numeric range; choices: the allowed strings, ``canonical`` mapping
    another accepted spelling to one of them; check: for a value no type and range
    describe (a list, a table), ``check(where, value)`` returns the value to keep or
    raises ValueError with what is expected; default: its value where a key may be
    left out (MISSING: it may not); doc: one line for --help and the docs;
    ``run_seed``: a scenario's seed of random draws, which a sweep derives for each
    of its runs.
    """

    kind: type | None = None
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] | None = None
    canonical: Callable[[str], str] | None = None
    check: Callable[[str, Any], Any] | None = None
    default: Any = MISSING
    doc: str = ""
    run_seed: bool = False
    optional: bool = False      # None is allowed too

    def allowed(self) -> str:
        """What the key takes, in words (``a number in [0, 20]``)."""
        if self.choices is not None:
            return "one of " + ", ".join(self.choices)
        if self.kind is bool:
            return "true or false"
        name = _NAMES.get(self.kind, "a value")
        if self.low is not None and self.high is not None:
            text = f"{name} in [{self.low:g}, {self.high:g}]"
        elif self.low is not None:
            text = f"{name} >= {self.low:g}"
        elif self.high is not None:
            text = f"{name} <= {self.high:g}"
        else:
            text = name
        return text + (" or none" if self.optional else "")


def check_value(key: str, value: Any, field: Field, error: type[Exception] = ConfigError) -> Any:
    """``value`` coerced to ``field.kind`` (numpy scalars, as a DataFrame gives them
    back, count as Python's), or ``error`` naming ``key`` in one line."""
    if value is None and field.optional:
        return None
    if field.check is not None:
        try:
            return field.check(key, value)
        except ValueError as err:
            raise error(str(err)) from None
    if isinstance(value, np.generic):
        value = value.item()
    ok_type = isinstance(value, field.kind) and not (field.kind is not bool
                                                      and isinstance(value, bool))
    if field.kind is float and isinstance(value, int) and not isinstance(value, bool):
        value, ok_type = float(value), True
    if (not ok_type or (field.kind is float and not math.isfinite(value))):
        raise error(f"{key} = {value!r}: expected {field.allowed()}")
    if field.canonical is not None:
        value = field.canonical(value)
    if field.choices is not None and value not in field.choices:
        raise error(f"{key} = {value!r}: expected {field.allowed()}")
    if (field.low is not None and value < field.low) or (field.high is not None
                                                         and value > field.high):
        raise error(f"{key} = {value!r}: expected {field.allowed()}")
    return value


def as_table(where: str, value: Any, error: type[Exception] = ConfigError) -> dict:
    """A table's value checked to be one.

    Parameters
    ----------
    where : str
        The table's name in the message (``sweep.grid``).
    value : object
        What the config holds there.
    error : type
        The exception to raise.

    Returns
    -------
    dict
        ``value``, when it is a dict; else ``error`` in one line naming ``where``.
    """
    if not isinstance(value, dict):
        raise error(f"{where} = {str(value)[:60]}: expected a table")
    return value


def unknown_key(name: str, allowed: Iterable[str]) -> str:
    """The one line that says a key (``name``: its dotted path, or its quoted name
    after a place) is unknown, and what the keys are."""
    return f"unknown key {name}: expected one of " + ", ".join(allowed)


def check_keys(where: str, table: dict, allowed: Iterable[str],
               error: type[Exception] = ConfigError) -> None:
    """Refuse a key a table may not hold.

    Parameters
    ----------
    where : str
        The table's dotted name ("" for the top level).
    table : dict
        The table.
    allowed : iterable of str
        The keys it may hold, in the order the message lists them.
    error : type
        The exception to raise, with :func:`unknown_key`'s line, for the first key
        not allowed.
    """
    allowed = tuple(allowed)
    for key in table:
        if key not in allowed:
            raise error(unknown_key(f"{where}.{key}" if where else key, allowed))


def check_table(where: str, table: Any, fields: dict[str, Field],
                error: type[Exception] = ConfigError) -> dict[str, Any]:
    """Every key of ``table`` checked against ``fields``; a key it leaves out takes its
    field's default. ``error`` in one line for a table that is not one, an unknown key
    (naming the allowed ones) or a missing one."""
    as_table(where, table, error)
    check_keys(where, table, fields, error)
    prefix = f"{where}." if where else ""
    out = {}
    for key, value in table.items():
        out[key] = check_value(f"{prefix}{key}", value, fields[key], error)
    for key, field in fields.items():
        if key not in out:
            if field.default is MISSING:
                raise error(f"missing key {prefix}{key}")
            out[key] = field.default
    return {key: out[key] for key in fields}


FIELD = "field"        # the dataclasses metadata key that holds a declared key's Field


def declared(kind: type | None = None, low: float | None = None, high: float | None = None,
             **options) -> Any:
    """A dataclass field that declares its key: a :class:`Field` in its metadata (and
    the Field's default, if it has one, as the dataclass default)."""
    spec = Field(kind, low, high, **options)
    if spec.default is MISSING:
        return dataclasses.field(metadata={FIELD: spec})
    default = spec.default
    if isinstance(default, (list, dict, set)):
        return dataclasses.field(default_factory=lambda: copy.copy(default),
                                 metadata={FIELD: spec})
    return dataclasses.field(default=default, metadata={FIELD: spec})


def declared_fields(cls: type) -> dict[str, Field]:
    """The declared keys of a dataclass, in order: name -> Field."""
    return {f.name: f.metadata[FIELD] for f in dataclasses.fields(cls) if FIELD in f.metadata}


def check_declared(obj: Any, error: type[Exception] = ConfigError, prefix: str = "") -> None:
    """Check (and coerce, in place: frozen dataclasses too) every declared key of a
    dataclass instance; ``error`` naming ``prefix`` + the key in one line."""
    for name, spec in declared_fields(type(obj)).items():
        value = check_value(f"{prefix}{name}", getattr(obj, name), spec, error)
        object.__setattr__(obj, name, value)
