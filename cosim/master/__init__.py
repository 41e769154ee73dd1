"""The co-simulation master on fmpy, split as libcosim splits one.

    slaves.py        one FMU instance (FMI 2.0 or 3.0) and the one check of an FMI call
    ordering.py      algebraic loops refused, the Gauss-Seidel order derived
    exchange.py      the slots of the outputs and the transfers to and from the FMUs
    algorithms.py    GaussSeidel, Jacobi: order and transfers, the initialization passes
    observers.py     Recorder
    manipulators.py  Change, Schedule: which communication point a change falls on
    execution.py     Execution: instantiate, initialize, run, terminate

Import each name from its module; this package re-exports nothing.
"""
