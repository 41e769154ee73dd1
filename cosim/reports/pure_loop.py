"""The closed loop of Fig. 7 with the pure block models, without FMI.

The same exchange as the master's Gauss-Seidel run of the .ssp: at every
communication point t the sensors sample the vehicle's outputs at t, the
controller samples the sensors, the fins turn the controller's commands and the
vehicle's relative surge speed at t into forces, and the vehicle integrates over
the step with those forces held. The initial outputs are made consistent as the
master's initialization does (a fixed point of the exchange at t = 0), and a
scenario's schedule applies at the communication points it falls on. So a run
here gives the master's results to the last bit
(tests/test_closed_loop_attitude.py), without the FMI calls and the build, and
the report's sensitivity runs use it. Only the default variants of the fins,
sensors and controller; the vehicle 6-DOF or planar.
"""
import math

import numpy as np

from fmus.controller.model import Controller
from fmus.fins.model import FIN_NAMES, QuasiSteadyFins
from fmus.sensors.model import Sensors
from fmus.vehicle.model import FORCE_NAMES, Vehicle
from fmus.vehicle.model_planar import PlanarVehicle

VEHICLES = {"6dof": Vehicle, "planar": PlanarVehicle}
# the vehicle inputs a schedule may set besides the fins' (the SSD leaves them undriven)
VEHICLE_INPUTS = tuple(f"ext_{n}" for n in FORCE_NAMES) + ("current_N", "current_E", "current_D")


def _controller_inputs(measured):
    return dict(depth=measured["depth_m"], roll=measured["roll"], pitch=measured["pitch"],
                heading=measured["heading"], p=measured["gyro_p"], q=measured["gyro_q"], r=measured["gyro_r"])


def _truth(outputs):
    return {name: outputs[name] for name in ("p", "q", "r", "fx", "fy", "fz", "psi", "depth")}


def run(parameters=None, stop_time=20.0, step_size=0.01, schedule=(), record=("vehicle.depth",),
        parameter_set="gen2", vehicle="6dof"):
    """Run the closed loop; returns a structured array with ``time`` and one column per record.

    parameters     {"component.variable": value} start values (component vehicle, fins,
                   sensors or controller); None: the parameter set's
    stop_time      s, a whole number of communication steps
    step_size      s, communication step
    schedule       [cosim.master.Change]: steps (ramps are refused) of controller tunables
                   and of the vehicle's ext_* and current_* inputs
    record         ["component.variable"] of outputs (vehicle, fins, sensors, controller)
                   or scheduled vehicle inputs
    parameter_set  "gen2" or "gen1"
    vehicle        "6dof" or "planar" (exact for motion in the horizontal plane)
    """
    values = {"vehicle": {}, "fins": {}, "sensors": {}, "controller": {}}
    for key, value in (parameters or {}).items():
        component, name = key.split(".")
        values[component][name] = value
    for change in schedule:
        if change.ramp_duration > 0:
            raise ValueError(f"pure_loop.run: ramps are not supported ({change.component}.{change.variable})")
        if (change.component, change.variable) not in [("vehicle", n) for n in VEHICLE_INPUTS] \
                and change.component != "controller":
            raise ValueError(f"pure_loop.run: cannot schedule {change.component}.{change.variable}")
    model = VEHICLES[vehicle](parameter_set, **values["vehicle"])
    fins = QuasiSteadyFins(parameter_set, **values["fins"])
    new_sensors = lambda: Sensors(parameter_set, **values["sensors"])
    controller_values = dict(values["controller"])
    inputs = dict.fromkeys(VEHICLE_INPUTS, 0.0)

    def fin_forces(commands, u_r):
        out = fins.outputs([commands[f"Phi_bias_{f}"] for f in FIN_NAMES],
                           [commands[f"kappa_{f}"] for f in FIN_NAMES], u_r)
        return out, [out[n] for n in FORCE_NAMES]

    def tau_and_current(fin):
        return ([f + inputs[f"ext_{n}"] for f, n in zip(fin, FORCE_NAMES)],
                [inputs["current_N"], inputs["current_E"], inputs["current_D"]])

    # initialization: iterate the exchange at t = 0 to its fixed point, as the master does
    fin = [0.0] * 6
    for _ in range(20):
        truth = model.outputs(*tau_and_current(fin))
        measured = new_sensors().sample(0.0, _truth(truth))
        initial = Controller(parameter_set, **controller_values)
        initial.stroke_bias, initial.curvature = initial.compute(_controller_inputs(measured))
        commands = initial.outputs()
        fin_out, new_fin = fin_forces(commands, truth["u_r"])
        if new_fin == fin:
            break
        fin = new_fin
    sensors, controller = new_sensors(), Controller(parameter_set, **controller_values)

    def row(t):
        nonlocal vehicle_out
        vehicle_out = model.outputs(*tau_and_current(fin))
        sources = {"vehicle": dict(vehicle_out, **inputs), "fins": fin_out, "sensors": measured,
                   "controller": commands}
        return [t] + [sources[c][n] for c, n in columns]

    columns = [tuple(key.split(".")) for key in record]
    steps = int(round(stop_time / step_size))
    if not math.isclose(steps * step_size, stop_time, rel_tol=1e-9):
        raise ValueError(f"stop_time {stop_time:g} s is not a whole number of steps of {step_size:g} s")
    vehicle_out = None
    rows = [row(0.0)]
    for n in range(steps):
        t = n * step_size
        retune = {}
        truth = vehicle_out  # the outputs row() computed, unless an input of the vehicle changes now
        for change in schedule:
            if change.time - 0.5 * step_size <= t < change.time + 0.5 * step_size:
                if change.component == "vehicle":
                    inputs[change.variable] = change.value
                    truth = None
                else:
                    retune[change.variable] = change.value
        if retune:
            controller.retune(retune)
        if truth is None:
            truth = model.outputs(*tau_and_current(fin))
        measured = sensors.sample(t, _truth(truth))
        commands = controller.sample(t, _controller_inputs(measured))
        fin_out, fin = fin_forces(commands, truth["u_r"])
        model.step(step_size, *tau_and_current(fin))
        rows.append(row((n + 1) * step_size))
    dtype = [("time", float)] + [(key, float) for key in record]
    return np.array([tuple(r) for r in rows], dtype=dtype)
