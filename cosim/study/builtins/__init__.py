"""Example sweep specs (``uuv-cosim sweep dive_gains``, ``uuv-cosim sweep dive_montecarlo``)."""
