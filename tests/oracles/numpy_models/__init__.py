"""The block models as they were on numpy (commit 81e2106), kept as test oracles for the
standard-library models in ``fmus/``: tests/test_numpy_oracle.py checks both agree to 1e-12.
They read the live parameter files, so a changed default changes both alike."""
