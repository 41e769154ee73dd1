"""Benchmark: what the vehicle's RK4 substep h_max costs and buys, on the 60 s dive
and the 20 s turn at a 10 ms communication step.

For h_max = 5 ms (the default: two substeps per step) and 10 ms (one), in this
process: the share of the run's time spent in the vehicle's integrator
(cProfile, cumulative time of Vehicle.step over the whole run), the wall time
(fastest of 3, without the profiler) relative to h_max = 5 ms, and the largest error of depth and heading against
a reference at h_max = 0.5 ms.

First, the vehicle's right-hand side against the numpy models it replaced (kept as
test oracles in tests/oracles/numpy_models), both in this process on the same random
states: the time per call of the scalar right-hand side ``_rhs`` (what RK4 evaluates),
of a 10 ms ``step`` (the FMU's work per default communication step) and of the
matrix form ``derivatives`` (what the stability analysis differentiates), fastest of
15 rounds with new and numpy interleaved, in CPU time (the 2 cores are shared), and
the new/numpy ratio.

Usage: python benchmarks/vehicle_substeps.py [--rhs-only]
"""
import cProfile
import math
import pstats
import sys
import tempfile
import time
import timeit
from pathlib import Path

import numpy as np

import cosim
from fmus.vehicle.model import Vehicle
from fmus.vehicle.model_6dof_full import FullVehicle

# the numpy models, kept for the tests, are the "before" of the right-hand side
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from oracles.numpy_models.vehicle.model import Vehicle as NumpyVehicle  # noqa: E402
from oracles.numpy_models.vehicle.model_6dof_full import FullVehicle as NumpyFullVehicle  # noqa: E402

RHS_CASES = (("6dof", Vehicle, NumpyVehicle), ("6dof_full", FullVehicle, NumpyFullVehicle))
ROUNDS = 15

CASES = (("dive", "vehicle.depth", 1.0, "m"), ("turn", "vehicle.psi", 180.0 / np.pi, "deg"))


def profiled(name, ssp, h_max, repeat=3):
    """(results, fastest wall time without the profiler, the integrator's share under it)."""
    wall = math.inf
    for _ in range(repeat):
        started = time.perf_counter()
        cosim.run(name, ssp=ssp, overrides={"vehicle.h_max": h_max})
        wall = min(wall, time.perf_counter() - started)
    profile = cProfile.Profile()
    profile.enable()
    result = cosim.run(name, ssp=ssp, overrides={"vehicle.h_max": h_max})
    profile.disable()
    stats = pstats.Stats(profile)
    step = sum(row[3] for key, row in stats.stats.items() if key[2] == "step" and key[0].endswith("model.py")
               and "vehicle" in key[0])
    total = sum(row[2] for row in stats.stats.values())
    return result.results, wall, step / total


def fastest_per_call(functions, calls):
    """Seconds per call of each of ``functions``, fastest of ROUNDS rounds of ``calls`` calls,
    the functions interleaved in every round (the machine's speed drifts between rounds)."""
    best = [math.inf] * len(functions)
    for _ in range(ROUNDS):
        for i, function in enumerate(functions):
            best[i] = min(best[i], timeit.timeit(function, number=calls, timer=time.process_time) / calls)
    return best


def right_hand_side_speed():
    """Print the time per call of _rhs, step and derivatives, new against numpy, per variant."""
    rng = np.random.default_rng(0)
    state = np.concatenate([rng.normal(0.0, 1.0, 3), [0.2, -0.3, 1.0], rng.normal(0.0, 0.3, 6)])
    tau, current = list(rng.normal(0.0, 1.0, 6)), [0.1, -0.05, 0.0]
    x = state.tolist()  # Python floats: numpy scalars would make every operation numpy's
    for name, new_class, old_class in RHS_CASES:
        new, old = new_class(), old_class()

        def steps(model, eta, nu):
            def step():  # every call from the same state
                model.eta, model.nu = eta, nu
                model.step(0.01, tau, current)
            return step
        cases = {"_rhs": ((lambda: new._rhs(x, tau, current)), (lambda: old._rhs(x, tau, current)), 2000),
                 "step(10 ms)": (steps(new, tuple(x[:6]), tuple(x[6:])), steps(old, state[:6], state[6:]), 500),
                 "derivatives": ((lambda: new.derivatives(x, tau, current)),
                                 (lambda: old.derivatives(state, np.array(tau), np.array(current))), 500)}
        report = []
        for label, (new_call, old_call, calls) in cases.items():
            fast, slow = fastest_per_call((new_call, old_call), calls)
            report.append(f"{label} {fast * 1e6:.1f} us (numpy {slow * 1e6:.1f} us, x{fast / slow:.2f})")
        print(f"{name:9s} " + ", ".join(report))


def main():
    right_hand_side_speed()
    if "--rhs-only" in sys.argv[1:]:
        return
    with tempfile.TemporaryDirectory() as tmp:
        ssp = cosim.build(Path(tmp))
        for name, signal, scale, unit in CASES:
            reference = cosim.run(name, ssp=ssp, overrides={"vehicle.h_max": 0.0005}).results[signal]
            rows = {h: profiled(name, ssp, h) for h in (0.005, 0.01)}
            base = rows[0.005][1]
            for h, (results, wall, share) in rows.items():
                error = np.max(np.abs(results[signal] - reference)) * scale
                print(f"{name:5s} h_max = {h * 1000:4.1f} ms: vehicle RK4 {100 * share:4.1f} % of the run, "
                      f"wall x{wall / base:.2f}, max |{signal} error| = {error:.2e} {unit}")


if __name__ == "__main__":
    main()
