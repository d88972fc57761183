"""Where a method that locates a fault line (the envelope, whose extra columns give
``line_db_inner``, ``line_db_bpfi``, ``estimated_fault_hz``, ``bin_hz`` and
``located_at``) finds BPFI, judged against the truth that the evaluation holds."""
from __future__ import annotations

import numpy as np
import pandas as pd

from datagen.dataset import CLASSES

COLUMNS = ("line_db_inner", "line_db_bpfi", "estimated_fault_hz", "bin_hz", "located_at")


def bpfi_found(scores: pd.DataFrame, threshold_db: float,
               fault_locations: pd.Series | None = None) -> np.ndarray:
    """Windows (n,) in which the envelope method finds BPFI: its inner-race score
    reaches ``threshold_db``, the line it locates near BPFI is itself a spectral peak
    standing that far above its background (sidebands alone do not count) and, given
    the true ``fault_locations`` (n,), it puts the fault on that bearing (one of the
    positions in ``located_at``)."""
    found = ((scores["line_db_inner"] >= threshold_db)
             & (scores["line_db_bpfi"] >= threshold_db)).to_numpy()
    if fault_locations is not None:
        found = found & np.array([isinstance(true, str) and isinstance(located, str)
                                  and true in located.split("|")
                                  for true, located in zip(fault_locations, scores["located_at"])],
                                 dtype=bool)
    return found


def bpfi_findings(y_true: np.ndarray, meta: pd.DataFrame, extra: pd.DataFrame,
                  threshold_db: float) -> dict:
    """For the inner-race windows: the share in which BPFI was found on the faulted
    bearing (:func:`bpfi_found`), overall and by severity, and the error of the estimated
    fault frequency against the record's BPFI (Hz and bins) where it was found."""
    inner = y_true == CLASSES.index("inner")
    if not inner.any():
        return {"n_inner_windows": 0}
    scores, meta = extra[inner], meta[inner]
    error_hz = np.abs(scores["estimated_fault_hz"].to_numpy() - meta["bpfi_hz"].to_numpy())
    found = bpfi_found(scores, threshold_db, meta["fault_location"])
    error_bins = (error_hz / scores["bin_hz"].to_numpy())[found]
    by_width = (pd.DataFrame({"width": meta["fault_width_mm"].to_numpy(), "found": found})
                .groupby("width")["found"].agg(["mean", "size"]).reset_index())
    return {
        "n_inner_windows": int(inner.sum()), "threshold_db": float(threshold_db),
        "found_rate": float(found.mean()),
        "median_error_hz": float(np.median(error_hz[found])) if found.any() else None,
        "median_error_bins": float(np.median(error_bins)) if found.any() else None,
        "within_one_bin_rate": float(np.mean(error_bins <= 1.0)) if found.any() else None,
        "by_severity": [{"fault_width_mm": float(r.width), "found_rate": float(r["mean"]),
                         "n": int(r["size"])} for _, r in by_width.iterrows()],
    }
