"""Child-process host for tests/test_portable.py, run by Debian's statically linked /usr/bin/python3:
one second of the vehicle FMU given on the command line, then whether a libpython got mapped.

Usage: static_python_dive.py FMU; prints the final depth and 'libpython mapped: True|False'."""
import sys

import fmpy

result = fmpy.simulate_fmu(sys.argv[1], stop_time=1.0, step_size=0.01, start_values={"fin_Z": 0.684},
                           output=["depth"])
with open("/proc/self/maps") as maps:
    mapped = "libpython3" in maps.read()
print("depth =", float(result["depth"][-1]))
print("libpython mapped:", mapped)
