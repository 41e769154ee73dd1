"""The experiment every block FMU declares as its DefaultExperiment, so that a host
which reads it (fmusim, ecos, the FMU Compliance Checker) needs no step or stop flag.

Written into the model description by both exporters (FMI 2.0 and 3.0). The blocks
are validated at a 0.01 s communication step (the vehicle substeps within it, the
sampled blocks sample on their own grid); the stop time is the dive's.
"""
START_TIME = 0.0   # s
STOP_TIME = 60.0   # s: the length of the dive scenario (cosim/scenario/builtins/dive.toml)
STEP_SIZE = 0.01   # s: the communication step the blocks are validated at
