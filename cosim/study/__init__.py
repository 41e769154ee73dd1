"""Sweeps and Monte Carlo studies (``cosim.sweep``, ``uuv-cosim sweep``): see
:mod:`cosim.study.sweep` for what each module of this package does, and
:mod:`cosim.study.spec` for the spec's keys. The built-in specs are in builtins/."""
