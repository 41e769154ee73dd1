"""Child process for tests/test_system_fmu.py: fmpy.simulate_fmu on Gen2Uuv.fmu as a single-FMU
user runs it, the dive's resurfacing command (controller.z_com = 0 at 30 s) given as an input
table; with --then-ours, our own build and run of the dive afterwards, in the same process.

usage: simulate_system_fmu.py FMU OUT.npz [START_VALUES_JSON] [--then-ours]

Writes the container's time and vehicle.depth (and, with --then-ours, our run's, its metrics,
and the file pythonfmu was imported from after the container ran) to OUT.npz. A process of
its own: a fresh one, the way an importing tool loads the FMU, apart from the many FMUs the
test process has run."""
import json
import sys

import fmpy
import numpy as np

RESURFACING_TIME = 30.0  # s


def resurfacing_input(z_com):
    """controller.z_com held at ``z_com``, stepped to 0 at 30 s (two rows at one time: a step)."""
    return np.array([(0.0, z_com), (RESURFACING_TIME, z_com), (RESURFACING_TIME, 0.0), (60.0, 0.0)],
                    dtype=[("time", float), ("controller.z_com", float)])


def main(fmu, out, start_values, then_ours):
    z_com = start_values.pop("controller.z_com", 0.4)
    result = fmpy.simulate_fmu(fmu, stop_time=60.0, output_interval=0.01, input=resurfacing_input(z_com),
                               start_values=start_values, output=["vehicle.depth"])
    saved = {"time": result["time"], "depth": result["vehicle.depth"]}
    if then_ours:
        import cosim

        saved["pythonfmu"] = np.array(sys.modules["pythonfmu"].__file__)
        ours = cosim.run("dive", algorithm="gauss-seidel", write_files=False)
        saved.update(ours_time=ours.results["time"], ours_depth=ours.results["vehicle.depth"],
                     metrics=np.array(json.dumps(ours.metrics)))
    np.savez(out, **saved)


if __name__ == "__main__":
    arguments = [a for a in sys.argv[1:] if a != "--then-ours"]
    main(arguments[0], arguments[1], json.loads(arguments[2]) if len(arguments) > 2 else {},
         "--then-ours" in sys.argv)
