"""The calibrated alarm (diagnostics.methods.alarm): a threshold per fault class on its
own evidence, an order statistic of the healthy validation windows chosen for a
confidence, one warning where they are too few; set by fit itself."""
import math
import warnings

import numpy as np
import pytest
from scipy import stats

from diagnostics.errors import AlarmWarning
from diagnostics.methods.alarm import calibrate, order_rank, windows_needed

FAULTS = ["inner", "outer", "rolling_element"]


def test_the_rank_is_the_largest_that_keeps_the_rate_with_the_confidence():
    for n, rate, delta in [(50, 0.05, 0.1), (203, 0.05 / 3, 0.1 / 3), (1000, 0.01, 0.05)]:
        k = order_rank(n, rate, delta)
        assert stats.binom.cdf(k - 1, n, rate) <= delta < stats.binom.cdf(k, n, rate)
    assert order_rank(44, 0.05, 0.1) == 0 and order_rank(45, 0.05, 0.1) == 1
    assert windows_needed(0.05, 0.1) == 45 == math.ceil(math.log(0.1) / math.log(0.95))


def test_the_threshold_keeps_the_rate_on_healthy_windows_to_come():
    """Over many draws of n healthy windows, the share of fresh healthy windows called
    faulty exceeds alpha in at most about delta of them."""
    rng = np.random.default_rng(0)
    over = 0
    for _ in range(400):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            alarm = calibrate(rng.standard_normal((600, 3)), FAULTS, 0.05, 0.1)
        fresh = rng.standard_normal((4000, 3))
        over += (alarm.exceedance(fresh) > 0).any(axis=1).mean() > 0.05
    assert over / 400 <= 0.1


def test_one_class_healthy_lines_do_not_mute_another_class():
    """A healthy window with a strong outer-race line raises the outer threshold only:
    a window of modest inner-race evidence is still called faulty, and inner."""
    healthy = np.zeros((300, 3))
    healthy[:, 0] = np.linspace(0, 5, 300)          # inner evidence up to 5 dB
    healthy[0, 1] = 36.0                              # one healthy BPFO line of 36 dB
    alarm = calibrate(healthy, FAULTS, 0.05, 0.1)
    assert alarm.thresholds["inner"] < 6 and alarm.enough_windows
    exceedance = alarm.exceedance(np.array([[9.7, 0.0, 0.0], [0.0, 20.0, 0.0]]))
    assert exceedance[0].argmax() == 0 and exceedance[0].max() > 0
    assert exceedance[1].max() <= 0


def test_too_few_healthy_windows_warn_once_and_take_the_largest():
    healthy = np.arange(32.0)[:, None].repeat(3, axis=1)
    with pytest.warns(AlarmWarning) as caught:
        alarm = calibrate(healthy, FAULTS, 0.05, 0.1)
    assert len(caught) == 1
    message = str(caught[0].message)
    assert "\n" not in message and "32 healthy validation windows" in message
    assert "at least 203" in message
    assert alarm.thresholds == {c: 31.0 for c in FAULTS} and not alarm.enough_windows
    assert alarm.val_false_alarm_rate == 0.0


def test_the_command_line_shows_the_warning_as_one_line(capsys):
    from diagnostics import cli
    cli._show_warning(AlarmWarning("32 healthy validation windows ..."), AlarmWarning,
                      "x.py", 1)
    assert capsys.readouterr().err == "diagnostics: warning: 32 healthy validation windows ...\n"
