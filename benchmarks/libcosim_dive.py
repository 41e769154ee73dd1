"""The 60 s closed-loop dive of the scenario ``dive`` (40 cm down, called back up at 30 s)
run by libcosim (libcosimpy) on a built .ssp, at a 10 ms step; prints the final depth.

Usage: python benchmarks/libcosim_dive.py SSP   (benchmarks/table.py times it as a whole process)
"""
import sys

STOP_TIME = 60.0
STEP = 0.01
RESURFACE_TIME = 30.0  # the dive scenario's schedule


def run_libcosim(ssp):
    """The final depth (m) of the dive run by libcosim on ``ssp``."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    execution = CosimExecution.from_ssp_file(str(ssp), step_size=int(round(STEP * 1e9)))
    index = {s.name.decode(): s.index for s in execution.slave_infos()}
    depth = {v.name.decode(): v.reference for v in execution.slave_variables(index["vehicle"])}["depth"]
    z_com = {v.name.decode(): v.reference for v in execution.slave_variables(index["controller"])}["z_com"]
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    manipulator = CosimManipulator.create_override()
    execution.add_manipulator(manipulator)
    execution.simulate_until(int(round(RESURFACE_TIME * 1e9)))
    manipulator.slave_real_values(index["controller"], [z_com], [0.0])
    execution.simulate_until(int(round(STOP_TIME * 1e9)))
    return float(observer.last_real_values(index["vehicle"], [depth])[0])


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__.strip().splitlines()[-1])
    print(f"final depth {run_libcosim(sys.argv[1]):.4f} m")
