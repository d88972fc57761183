"""The diagnostic methods behind one estimator interface (:mod:`.base`), and their
registry: a new method is one module with a :class:`~.base.Method` subclass and one
line in :data:`METHODS`.

- ``envelope`` (:mod:`.envelope`): lines of the squared envelope spectrum in the
  kurtogram's band; fits three thresholds and a search window on val.
- ``features-rf`` / ``features-linear`` (:mod:`.features`): time-domain statistics and
  envelope amplitudes at the characteristic lines, into a random forest or a
  logistic regression.
- ``cnn`` (:mod:`.cnn`): a WDCNN on raw windows, early-stopped on val.
- ``cnn-linemap`` (:mod:`.linemap_cnn`): a small network on each bearing's line maps,
  the machine judged by its worst bearing, early-stopped on val.

Beside them: :mod:`.alarm`, the calibrated alarm every method's fit sets on the
validation split's healthy windows; :mod:`.linemap`, what the line-map methods share;
:mod:`.adapter`, a method as a scikit-learn classifier of one table (Pipeline,
cross_val_score).
"""
from __future__ import annotations

from pathlib import Path

from datagen.dataset import CLASSES

from ..errors import ArgumentError, MethodError
from ..representations.windows import WindowSpec, is_finite_number
from ..runfolder import read_method_info, require_listed
from .alarm import Alarm
from .base import METHOD_FILE, METHOD_VERSION, Method
from .cnn import CNNMethod
from .envelope import EnvelopeMethod
from .features import LinearMethod, RandomForestMethod
from .linemap_cnn import LineMapNetMethod

METHODS: dict[str, type[Method]] = {
    "envelope": EnvelopeMethod,
    "features-rf": RandomForestMethod,
    "features-linear": LinearMethod,
    "cnn": CNNMethod,
    "cnn-linemap": LineMapNetMethod,
}


def method_class(name: str) -> type[Method]:
    """The class registered under ``name``; ArgumentError naming the choices."""
    if name not in METHODS:
        raise ArgumentError(f"method {name!r}: expected one of " + ", ".join(METHODS))
    return METHODS[name]


def make_method(name: str, window: WindowSpec | None = None, **params) -> Method:
    """A new, unfitted method by its registered name.

    Parameters
    ----------
    name : str
        A key of :data:`METHODS`.
    window : WindowSpec, optional
        The windows it cuts (default: the method's own, ``DEFAULT_WINDOW``).
    **params
        Its parameters (the class's ``PARAMS``); the others take their defaults.

    Returns
    -------
    Method

    Raises
    ------
    ArgumentError
        An unknown method or parameter, or a bad value, in one line naming it.

    Examples
    --------
    >>> from diagnostics.methods import make_method
    >>> method = make_method("features-rf", seed=3)
    >>> method.name, method.seed, method.window.length
    ('features-rf', 3, 8192)
    >>> make_method("features-rf", seed=-1)
    Traceback (most recent call last):
    ...
    diagnostics.errors.ArgumentError: seed = -1: expected an integer from 0 to 2**32 - 1
    """
    return method_class(name)(window, **params)


def read_alarm(data, path: Path) -> Alarm | None:
    """method.json's ``alarm``: None, or an Alarm whose thresholds are numbers for
    the fault classes; MethodError naming the file otherwise."""
    if data is None:
        return None
    faults = [c for c in CLASSES if c != "normal"]
    try:
        alarm = Alarm.from_dict(data)
    except TypeError:
        raise MethodError(f"{path}: alarm = {str(data)[:60]}: not an alarm's table") from None
    if list(getattr(alarm.thresholds, "keys", lambda: [])()) != faults or not all(
            is_finite_number(t) for t in alarm.thresholds.values()):
        raise MethodError(f"{path}: alarm thresholds = {str(alarm.thresholds)[:60]}: expected "
                          "a number for each of " + ", ".join(faults))
    return alarm


def load_method(rundir: str | Path) -> Method:
    """The trained method of a run folder (``diagnostics train``, :meth:`Method.save`).

    Its files are read without running code: the CNN's weights with
    ``weights_only=True``, a feature pipeline with skops from the types it is made of.

    Parameters
    ----------
    rundir : str or Path
        The run folder, holding method.json.

    Returns
    -------
    Method
        The fitted method, its ``trained_on_`` read back.

    Raises
    ------
    MethodError
        In one line naming what is missing or damaged (no method.json, another
        version, a model file that does not load).
    """
    rundir = Path(rundir)
    path = rundir / METHOD_FILE
    info = read_method_info(rundir, METHOD_VERSION)
    try:
        method = make_method(info["method"], WindowSpec.from_dict(info["window"]),
                             **info["params"])
    except (ArgumentError, TypeError) as err:
        raise MethodError(f"{path}: {err}") from None
    if method.window.length is None or method.window.channels is None:
        raise MethodError(f"{path}: window without a length or channels (not a trained run)")
    require_listed(rundir, info, method.run_files())
    method.load_state(info["fitted"], rundir)
    method.alarm_ = read_alarm(info.get("alarm"), path)
    method.trained_on_ = info.get("trained_on") or {}
    return method


__all__ = ["METHODS", "METHOD_FILE", "Method", "load_method", "make_method",
           "method_class"]
