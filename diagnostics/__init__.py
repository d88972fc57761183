"""diagnostics: bearing-fault diagnosis on the datasets of :mod:`datagen`.

From Python (no torch is loaded until a CNN is built)::

    import diagnostics
    method = diagnostics.train("data/quick", "envelope", out="data/runs/envelope")
    report = diagnostics.evaluate("data/runs/envelope", "data/quick", split="test")
    records = diagnostics.predict(method, "data/quick", split="test")

- :func:`train`, :func:`evaluate`, :func:`predict`, :func:`predictions` (api);
- :data:`METHODS`, the registry, :func:`make_method`, :func:`load_method`;
- :class:`WindowSpec` and :func:`load_windows`, a split as (X, y, meta);
- the errors: :class:`DiagnosticsError`, :class:`ArgumentError`, :class:`MethodError`,
  :class:`WindowError`.
"""
from .api import evaluate, predict, predictions, train
from .errors import ArgumentError, DiagnosticsError, MethodError, WindowError
from .methods import METHODS, Method, load_method, make_method
from .representations.windows import WindowSpec, load_windows

__all__ = ["ArgumentError", "DiagnosticsError", "METHODS", "Method", "MethodError",
           "WindowError", "WindowSpec", "evaluate", "load_method", "load_windows",
           "make_method", "predict", "predictions", "train"]
