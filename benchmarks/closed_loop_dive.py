"""Benchmark: the 60 s closed-loop dive at a 10 ms communication step, run

  (a) by our master (cosim, Gauss-Seidel, on fmpy),
  (k) the same with its step kernel off (UUV_COSIM_STEP_KERNEL=0: every FMI call
      from Python, cosim.master.kernel),
  (b) by libcosim (libcosimpy) on the same .ssp,
  (c) as the same pure models called in one Python loop, no FMI,
  (p) as the FMUs' own block slaves called by the master's algorithm in this
      process, no FMI (cosim.reports.pure_loop): a - p is what the FMI calls cost,

all in this process, and printed as wall times, real-time factors and the
ratios a/b, a/k, a/c and a/p. Usage: python benchmarks/closed_loop_dive.py [--repeat N]
"""
import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np
from libcosim_dive import RESURFACE_TIME, STEP, STOP_TIME, run_libcosim  # b, and the dive's times

import cosim
from cosim.master import kernel
from cosim.master.manipulators import Change
from cosim.reports import pure_loop
from fmus.controller.model import Controller
from fmus.environment.model import Current
from fmus.fins.model import FIN_NAMES, QuasiSteadyFins
from fmus.guidance.model import SetPoints
from fmus.sensors.model import Sensors
from fmus.vehicle.model import Vehicle


def run_master(ssp):
    result = cosim.run("dive", ssp=ssp, stop_time=STOP_TIME, step_size=STEP)
    return float(result.results["vehicle.depth"][-1])


def run_master_calls_from_python(ssp):
    """a with the step kernel off: every FMI call of a step made from Python."""
    before = os.environ.get(kernel.SWITCH)
    os.environ[kernel.SWITCH] = "0"
    try:
        return run_master(ssp)
    finally:
        if before is None:
            del os.environ[kernel.SWITCH]
        else:
            os.environ[kernel.SWITCH] = before


def run_pure_models():
    """The same closed loop, in the Gauss-Seidel order, on the block models themselves: all six
    of the .ssp's (the set-point guidance's commands go to the controller, which keeps its own
    set points while they say guided = 0)."""
    vehicle, fins, sensors, controller = Vehicle(), QuasiSteadyFins(), Sensors(), Controller()
    water, guidance = Current(), SetPoints()  # the environment block: still water, as in the .ssp
    steps = int(round(STOP_TIME / STEP))
    tau = np.zeros(6)
    for n in range(steps):
        t = n * STEP
        if abs(t - RESURFACE_TIME) < 0.5 * STEP:
            controller.retune({"z_com": 0.0})
        water.advance_to(t)
        current = water.velocity()
        truth = vehicle.outputs(tau, current)
        measured = sensors.sample(t, truth)
        guided = guidance.sample(t, truth["x"], truth["y"])
        commands = controller.sample(t, dict(depth=measured["depth_m"], roll=measured["roll"],
                                             pitch=measured["pitch"], heading=measured["heading"],
                                             p=measured["gyro_p"], q=measured["gyro_q"], r=measured["gyro_r"],
                                             **guided))
        forces = fins.outputs([commands[f"Phi_bias_{f}"] for f in FIN_NAMES],
                              [commands[f"kappa_{f}"] for f in FIN_NAMES], truth["u_r"])
        tau = np.array([forces[k] for k in ("X", "Y", "Z", "K", "M", "N")])
        vehicle.step(STEP, tau, current)
    return float(vehicle.eta[2])


def run_block_slaves():
    """The same closed loop on the block slaves the FMUs wrap, through the master's algorithm
    and exchange rules, without FMI."""
    resurface = [Change(RESURFACE_TIME, "controller", "z_com", 0.0)]
    return float(pure_loop.run(stop_time=STOP_TIME, step_size=STEP, schedule=resurface)["vehicle.depth"][-1])


def cases(ssp):
    """[(label, function, arguments)] of a, k, b, c and p on the built ``ssp``."""
    return [("a: our master (fmpy, Gauss-Seidel)", run_master, (ssp,)),
            ("k: a, the step kernel off", run_master_calls_from_python, (ssp,)),
            ("b: libcosim (libcosimpy)", run_libcosim, (ssp,)),
            ("c: pure models, one Python loop", run_pure_models, ()),
            ("p: block slaves, no FMI (pure_loop)", run_block_slaves, ())]


def timed_rounds(cases, repeat):
    """({case letter: [its wall time in each of ``repeat`` rounds]}, {case letter: its result}):
    the cases run in turn, round after round, so a change in the machine's speed reaches
    every case alike."""
    times, results = {label[0]: [] for label, _, _ in cases}, {}
    for _ in range(repeat):
        for label, function, arguments in cases:
            start = time.perf_counter()
            results[label[0]] = function(*arguments)
            times[label[0]].append(time.perf_counter() - start)
    return times, results


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=3,
                        help="rounds of every case, in turn; each case's fastest counts (default 3)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        ssp = cosim.build(Path(tmp))
        rounds, depths = timed_rounds(cases(ssp), args.repeat)
        times = {key: min(seconds) for key, seconds in rounds.items()}
        for label, _, _ in cases(ssp):
            seconds = times[label[0]]
            print(f"{label:40s} {seconds:7.2f} s wall, real-time factor {STOP_TIME / seconds:6.1f}, "
                  f"final depth {depths[label[0]]:.4f} m")
    print(f"a/b = {times['a'] / times['b']:.2f}   (target <= 0.4)")
    print(f"a/k = {times['a'] / times['k']:.2f}   (the step kernel's part)")
    print(f"a/c = {times['a'] / times['c']:.2f}   (target <= 1.6)")
    print(f"a/p = {times['a'] / times['p']:.2f}   (the FMI calls' share: 1 - p/a = {1 - times['p'] / times['a']:.0%})")


if __name__ == "__main__":
    main()
