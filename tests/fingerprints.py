"""What the behaviour checks share (tests/test_fingerprints.py, tests/test_steady_samples.py):
the platform a fingerprint was recorded on, and the switch that records them again.

numba and torch compile for the CPU they run on, and numpy and the BLAS pick their
kernels by it, so the samples and what a method learns from them move by float
rounding from one CPU or library version to another. The checks therefore compare
to stated tolerances everywhere, and exactly (bytes, every prediction) only on the
platform the fingerprints were recorded on (``recorded_on``).

Record them again, after a change that alters behaviour on purpose (and say so in
its commit), with::

    RECORD_FINGERPRINTS=1 .venv/bin/python -m pytest -q tests/test_fingerprints.py \\
        tests/test_steady_samples.py -k quick

which writes tests/data/quick_predictions.json and tests/data/quick_samples.npz from
the code as it is (the tests that record say so, skipped).
"""
from __future__ import annotations

import os
from pathlib import Path

DATA = Path(__file__).parent / "data"
RECORDING = os.environ.get("RECORD_FINGERPRINTS") == "1"


def platform() -> dict[str, str]:
    """The CPU model (as LLVM names it), its cores (a network trains on as many
    threads) and the versions that decide the float rounding of the samples and of the
    trained methods."""
    import llvmlite.binding as llvm
    import numba
    import numpy
    import scipy
    import sklearn
    import torch
    return {"cpu": llvm.get_host_cpu_name(), "cores": os.cpu_count(), "numba": numba.__version__,
            "numpy": numpy.__version__, "scipy": scipy.__version__,
            "sklearn": sklearn.__version__, "torch": torch.__version__}
