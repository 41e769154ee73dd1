"""Benchmark: the 60 s dive (10 ms step, every output recorded) on the whole loop as one FMU
against our master on the block FMUs of the same build, all in this process:

  (a) our master on the block FMUs of the .ssp (``cosim.run("dive", ssp=...)``),
  (b) our master on Gen2Uuv.fmu (``cosim.run("dive", fmu=...)``),
  (c) fmpy.simulate_fmu on Gen2Uuv.fmu, as a single-FMU tool runs it (the resurfacing as
      an input table),

each including unpacking and loading its FMUs, interleaved N times (a, b, c, a, b, c, ...);
prints the median wall and CPU times (this process's: the FMUs' Python runs in it) and
the ratios b/a and c/a of both; on a shared machine the CPU times' ratios vary less.
Usage: python benchmarks/system_fmu_dive.py [--repeat N]
"""
import argparse
import statistics
import tempfile
import time
from pathlib import Path

import fmpy
import numpy as np

import cosim
from cosim.cli import main as cli
from cosim.system.container import SYSTEM_FMU_NAME

RESURFACING_TIME = 30.0  # s, the dive scenario's schedule
DIVE_DEPTH = 0.4  # m, the Gen2 set's controller.z_com


def on_the_ssp(build):
    return cosim.run("dive", ssp=build / "gen2_uuv.ssp", write_files=False)


def on_the_fmu(build):
    return cosim.run("dive", fmu=build / SYSTEM_FMU_NAME, write_files=False)


def with_fmpy(build):
    resurfacing = np.array([(0.0, DIVE_DEPTH), (RESURFACING_TIME, DIVE_DEPTH), (RESURFACING_TIME, 0.0), (60.0, 0.0)],
                           dtype=[("time", float), ("controller.z_com", float)])
    return fmpy.simulate_fmu(str(build / SYSTEM_FMU_NAME), stop_time=60.0, output_interval=0.01,
                             input=resurfacing)


CLOCKS = {"wall": time.perf_counter, "cpu": time.process_time}
CASES = {"a: our master, the block FMUs (.ssp)": on_the_ssp, "b: our master, Gen2Uuv.fmu": on_the_fmu,
         "c: fmpy.simulate_fmu, Gen2Uuv.fmu": with_fmpy}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        build = Path(tmp)
        assert cli.main(["build", "--system-fmu", "--out", str(build)]) == 0
        times = {clock: {name: [] for name in CASES} for clock in CLOCKS}
        for _ in range(args.repeat):
            for name, case in CASES.items():
                started = {clock: read() for clock, read in CLOCKS.items()}
                case(build)
                for clock, read in CLOCKS.items():
                    times[clock][name].append(read() - started[clock])
    for clock, measured in times.items():
        medians = {name: statistics.median(values) for name, values in measured.items()}
        for name, values in measured.items():
            print(f"{clock} {name}: median {medians[name]:.2f} s ({', '.join(f'{v:.2f}' for v in values)})")
        a, b, c = medians.values()
        print(f"{clock}: b/a = {b / a:.2f}, c/a = {c / a:.2f}")


if __name__ == "__main__":
    main()
