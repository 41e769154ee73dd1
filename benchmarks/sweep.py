"""Benchmark: sweeps, measured side by side in one process and printed as ratios.

  (a) the bare execution of one run (a 30 s dive): instances reused, no build, no I/O;
  (b) the per-run cost inside a sweep of N such runs in this process (workers = 1),
      its system from the build cache: target b/a <= 1.15;
  (c) the throughput of the same sweep on 1 and on 2 local worker processes:
      target (runs/s with 2) / (runs/s with 1) >= 1.8 on a 2-core machine;
  (d) the same through a dask.distributed LocalCluster of two worker processes:
      target >= 1.7 x one worker.

Usage: python benchmarks/sweep.py [--runs N] [--no-dask]   (N = 24 by default)
"""
import argparse
import tempfile
import time
from pathlib import Path

import cosim
from cosim.runner.runner import execute, new_execution
from cosim.scenario.definition import load as load_scenario
from cosim.study.sweep import sweep
from cosim.system.ssd import load_system

STOP_TIME = 30.0


def spec(runs):
    return {"scenario": "dive", "stop_time": STOP_TIME, "metrics": ["dive: time to 90 % of z_com"],
            "grid": {"controller.K_z": [250.0 + 10.0 * i for i in range(runs)]}}


def bare_execution(ssp, runs):
    """Seconds per run of the runs alone: the same gains, one reused Execution."""
    system = load_system(ssp)
    scenario = load_scenario("dive")
    scenario.stop_time = STOP_TIME
    execution = new_execution(system, scenario)
    execute(execution, scenario)  # instantiate outside the timing, as a sweep worker does once
    total = 0.0
    try:
        for i in range(runs):
            scenario.parameters["controller.K_z"] = 250.0 + 10.0 * i
            started = time.perf_counter()
            execute(execution, scenario)
            total += time.perf_counter() - started
    finally:
        execution.terminate()
    return total / runs


def timed_sweep(runs, **where):
    """(seconds for the whole sweep, its systems from the build cache, the wall time of its runs summed)."""
    sweep(spec(1), workers=1)  # the build cache holds the system from here on
    started = time.perf_counter()
    result = sweep(spec(runs), **where)
    elapsed = time.perf_counter() - started
    assert not result.failed, result.failed
    return elapsed, sum(row["wall_time_s"] for row in result.rows)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=24,
                        help="runs per sweep (default 24: enough to amortize each worker's start, about a second)")
    parser.add_argument("--no-dask", action="store_true", help="skip the Dask cluster")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        ssp = cosim.build(Path(tmp))
        bare = bare_execution(ssp, args.runs)
    one, _ = timed_sweep(args.runs, workers=1)
    two, _ = timed_sweep(args.runs, workers=2)
    print(f"(a) bare execution          {bare:7.3f} s per run")
    print(f"(b) in a sweep, 1 process   {one / args.runs:7.3f} s per run   b/a = {one / args.runs / bare:.3f}"
          "  (target <= 1.15)")
    print(f"(c) 2 worker processes      {two / args.runs:7.3f} s per run   throughput x{one / two:.2f}"
          "  (target >= 1.8)")
    if not args.no_dask:
        from distributed import Client, LocalCluster
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
                Client(cluster) as client:
            timed_sweep(2, client=client)  # start the workers' interpreters and caches
            dask, _ = timed_sweep(args.runs, client=client)
        print(f"(d) Dask, 2 worker processes {dask / args.runs:6.3f} s per run   throughput x{one / dask:.2f}"
              "  (target >= 1.7)")


if __name__ == "__main__":
    main()
