"""The calibrated alarm: healthy or not decided class by class, each fault class's
evidence against its own threshold, set on healthy validation windows so that the
false-alarm rate holds with a stated confidence.

A window is faulty when any fault class's evidence exceeds that class's threshold (the
method then names the likeliest of those classes, Method.labels_of). One class's
healthy lines (a strong BPFO line on healthy windows) raise that class's threshold
only, never another's.

Each of the K fault classes gets a share of the false-alarm budget (Bonferroni):
rate alpha / K with confidence 1 - delta / K, so that the union, a window called
faulty by any class, keeps alpha with confidence 1 - delta. A class's threshold is
the k-th largest of its evidence on the n healthy validation windows, k the largest
integer with binom.cdf(k - 1, n, alpha / K) <= delta / K (the distribution-free
tolerance bound: the chance that more than alpha / K of the healthy windows to come
exceed the k-th largest of n is that binomial probability). With too few windows for
any k (n < ln(delta / K) / ln(1 - alpha / K)) the threshold is the largest healthy
evidence and an :class:`~diagnostics.errors.AlarmWarning` says so.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass
import math
import warnings
from typing import Any

import numpy as np
from scipy import stats

from ..errors import AlarmWarning

RULE = "per-class order statistic, Bonferroni over the fault classes"


def order_rank(n: int, rate: float, delta: float) -> int:
    """The largest k (0 when none) such that the k-th largest of n healthy scores
    exceeds at most ``rate`` of healthy windows with confidence 1 - ``delta``:
    binom.cdf(k - 1, n, rate) <= delta."""
    ranks = np.arange(1, n + 1)
    ok = ranks[stats.binom.cdf(ranks - 1, n, rate) <= delta]
    return int(ok.max()) if ok.size else 0


def windows_needed(rate: float, delta: float) -> int:
    """The fewest healthy windows for which order_rank is at least 1:
    ln(delta) / ln(1 - rate), rounded up."""
    return math.ceil(math.log(delta) / math.log1p(-rate) - 1e-9)


@dataclass(frozen=True)
class Alarm:
    """A calibrated alarm (method.json's ``alarm``).

    thresholds: per fault class, the evidence above which it calls a window faulty;
    false_alarm_rate (alpha) and delta: what was asked; n_healthy: the healthy
    validation windows it was set on; rank: k, the order statistic (k-th largest; 1
    where too few windows gave none); enough_windows: whether n_healthy reached
    windows_needed; val_false_alarm_rate: the share of those windows it calls faulty.
    """

    thresholds: dict[str, float]
    false_alarm_rate: float
    delta: float
    n_healthy: int
    rank: int
    windows_needed: int
    enough_windows: bool
    val_false_alarm_rate: float
    rule: str = RULE

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> "Alarm":
        return cls(**data)

    def exceedance(self, evidence: np.ndarray) -> np.ndarray:
        """(n, K) each fault class's evidence (n, K, thresholds' order) less its
        threshold: a window is faulty where one is > 0."""
        return evidence - np.array(list(self.thresholds.values()))[None, :]


def calibrate(healthy: np.ndarray, classes: list[str], false_alarm_rate: float,
              delta: float) -> Alarm:
    """The alarm of healthy validation windows' evidence.

    Parameters
    ----------
    healthy : ndarray of shape (n, K)
        Each fault class's evidence on the n healthy validation windows.
    classes : list of str
        The K fault classes, the columns' order.
    false_alarm_rate : float
        alpha, in (0, 1): the share of healthy windows the union may call faulty.
    delta : float
        In (0, 1): the chance that the rate on healthy windows to come exceeds alpha.

    Returns
    -------
    Alarm
        With its thresholds; warns (AlarmWarning, one line) where n is too small for
        the rate and confidence asked.
    """
    n, k_classes = healthy.shape
    rate, share = false_alarm_rate / k_classes, delta / k_classes
    needed = windows_needed(rate, share)
    rank = order_rank(n, rate, share)
    if rank == 0:
        warnings.warn(f"{n} healthy validation windows for a false-alarm rate of "
                      f"{false_alarm_rate:g} with confidence {1 - delta:g} over {k_classes} "
                      f"fault classes: that asks for at least {needed}; each threshold is "
                      "the largest healthy evidence", AlarmWarning, stacklevel=3)
    ordered = np.sort(healthy, axis=0)[::-1]          # largest first
    thresholds = ordered[max(rank, 1) - 1]
    called = (healthy > thresholds[None, :]).any(axis=1)
    return Alarm({c: float(t) for c, t in zip(classes, thresholds)}, float(false_alarm_rate),
                 float(delta), int(n), max(rank, 1), needed, rank > 0,
                 float(called.mean()) if n else 0.0)
