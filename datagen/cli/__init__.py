"""The command line: ``datagen simulate | generate | info | verify | import | compare``
(:mod:`.main`), a thin layer on the Python API; :mod:`.runner` is the runner both
packages' command lines share (one-line errors, exit codes)."""
