"""The uuv-cosim blocks: one sub-package per FMU (vehicle, fins, sensors,
controller, environment), each a model on the standard library only (floats,
tuples, ``math``, ``random``) plus a slave description that pythonfmu exports as
FMI 2.0 and pythonfmu3 as FMI 3.0, and the shared support in :mod:`fmus.common`.

Everything inside ``fmus`` imports its siblings relatively, so that
``uuv-cosim build`` can bundle a block under a package name unique to its FMU
(pythonfmu issue #228: all pythonfmu and pythonfmu3 FMUs in a process share
``sys.modules``).
"""
