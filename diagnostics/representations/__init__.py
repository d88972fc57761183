"""What a method reads of a record: the first stage of the diagnostics.

- :mod:`.windows`: windows cut from a dataset's records at read time (WindowSpec,
  WindowArray, load_windows), every dataset read through :mod:`datagen.dataset`;
- :mod:`.lines`: the lines of every bearing of a record's machine, in Hz;
- :mod:`.envelope_lines`: lines found in the squared envelope spectrum (BPFI with its
  sidebands, any line; amplitudes at orders of the shaft speed);
- :mod:`.window_features`: time-domain statistics and envelope amplitudes of windows,
  as scikit-learn transformers;
- :mod:`.linemaps`: line maps, a bearing's lines read in a stack of squared envelope
  spectra over their own background;
- :mod:`.bearingwise`: a window judged bearing by bearing on its line maps, the
  machine by its worst.

Nothing here imports torch, a method or the evaluation.
"""
