"""The realism report (``datagen compare``): how the windows of a simulated dataset
differ from those of measured datasets, per class and per statistic, to calibrate a
simulated population against measured machines (docs/realism.md).

- :mod:`.statistics`: the statistics of a window (line prominences in the squared
  envelope spectrum, kurtosis, crest factor, the kurtogram, the envelope's floor,
  the spectrum's shape);
- :mod:`.windows`: the records' windows, on the channel nearest their bearing;
- :mod:`.summary`: quantiles, coverage, a statistic's AUC, a two-sample classifier's;
- :mod:`.compare`: the report, per measured dataset and class;
- :mod:`.output`: the report as JSON and as a table; :mod:`.figures`: histograms.
"""
from .compare import ALL_MEASURED, Realism, compare
from .output import REALISM_FILE, read_realism, report_table, write_realism
from .statistics import DESCRIPTIONS, STATISTICS, window_statistics
from .windows import CHANNEL_RULE

__all__ = ["ALL_MEASURED", "CHANNEL_RULE", "DESCRIPTIONS", "REALISM_FILE", "Realism",
           "STATISTICS", "compare", "read_realism", "report_table", "window_statistics",
           "write_realism"]
