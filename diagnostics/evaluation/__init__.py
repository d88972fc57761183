"""What a trained method's predictions are worth, against the truth the methods never
see:

- :mod:`.split_report`: a split scored and reported (predictions, alarms, detection,
  metrics.json);
- :mod:`.metrics`: accuracy, F1, confusion and breakdowns by SNR, speed and severity;
- :mod:`.limits`: the smallest fault detected at each SNR;
- :mod:`.findings`: where the envelope found BPFI, and how near.
"""
