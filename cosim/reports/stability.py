"""Linear stability of the vehicle variants in steady surge: trim, Jacobian, modes.

For each vehicle variant (the default ``6dof`` and ``6dof_full``) and each
surge speed U from 0 to 1.2 m/s: the trim is the straight, level run at u = U
in still water, held by the surge force tau_X = -X(U) that balances the drag
(for the symmetric hull nothing else is needed: checked); the Jacobian
A = df/dx of the 12-state vehicle x' = f(x, tau) is taken there by central
differences of the pure model (``Vehicle.derivatives``), tau held at its trim
value. No dynamic state depends on x, y, z or psi, and these four depend on
one another only in a chain (y' on psi), so four eigenvalues are 0: position
and heading are restored by nothing, as for any vehicle without position or
heading feedback. The other eight are the
eigenvalues (scipy.linalg.eig) of A restricted to u, v, w, p, q, r, phi, theta,
each named by where its eigenvector lives: surge (u), heave-pitch (w, q,
theta), sway-yaw (v, r), roll (p, phi).
The fins' thrust-speed slope (fins block) is not in this 12-state system: the
fins' forces are its inputs, held.

The paragraph above is also the method section of the report
(:mod:`cosim.reports.stability_report`, ``uuv-cosim stability``: ``METHOD``); the
model card quotes these modes too (:mod:`cosim.reports.card_numbers`).
"""
from dataclasses import dataclass

from fmus.vehicle.model import STATE_NAMES, Vehicle
from fmus.vehicle.model_6dof_full import FullVehicle

from ..catalog import PARAMETER_SETS

VEHICLES = {"6dof": Vehicle, "6dof_full": FullVehicle}
MODES = {"surge": ("u",), "heave-pitch": ("w", "q", "theta"), "sway-yaw": ("v", "r"), "roll": ("p", "phi")}
INTEGRATORS = ("x", "y", "z", "psi")
INDEX = {name: i for i, name in enumerate(STATE_NAMES)}
DYNAMIC = [INDEX[s] for s in STATE_NAMES if s not in INTEGRATORS]
SPEEDS = tuple(round(1.2 * i / 24, 10) for i in range(25))  # m/s: 0 to 1.2 in steps of 0.05
STEP = 1e-6    # central-difference step on every state (m, rad, m/s, rad/s)
NEUTRAL = 1e-6  # |Re lambda| below this (1/s) counts as neutral: the differences' round-off is near 1e-9
METHOD = __doc__.split("\n\n")[1].replace("\n", " ")  # the report states the method as this docstring does


@dataclass
class Mode:
    """One eigenvalue and the mode its eigenvector belongs to."""
    kind: str
    value: complex


def trim(vehicle, speed):
    """(state, tau) of the straight level run at u = speed (m/s) in still water."""
    import numpy as np
    state = np.zeros(12)
    state[INDEX["u"]] = speed
    tau = np.zeros(6)
    tau = np.array(vehicle.M) @ -np.array(vehicle.accelerations(state[:6], state[6:], tau))  # makes nu' = 0
    if np.max(np.abs(tau[1:])) > 1e-9 * max(1.0, abs(tau[0])):
        raise ValueError(f"the straight run at u = {speed} m/s needs more than a surge force: tau = {tau}")
    return state, tau


def jacobian(vehicle, speed):
    """A = df/dx (12, 12) at the trim of ``speed``: central differences, Richardson-extrapolated.

    The quadratic drag c |v| v has a kink in its second derivative at v = 0, where the
    trim sits: a central difference of step h sees a false linear damping c h there.
    That error is exactly linear in h, so 2 D(h) - D(2 h) removes it (and keeps the
    smooth terms' error at O(h^2))."""
    import numpy as np
    state, tau = trim(vehicle, speed)
    current = np.zeros(3)

    def central(step):
        A = np.zeros((12, 12))
        for i in range(12):
            dx = np.zeros(12)
            dx[i] = step
            A[:, i] = (np.array(vehicle.derivatives(state + dx, tau, current))
                       - np.array(vehicle.derivatives(state - dx, tau, current))) / (2 * step)
        return A

    return 2.0 * central(STEP) - central(2.0 * STEP)


def modes(A):
    """The eight eigenvalues of A's dynamic part as Modes, each named by the states its
    eigenvector lives in (ValueError if anything depended on x, y, z or psi)."""
    import numpy as np
    import scipy.linalg  # lazy: a quarter second that every CLI start would pay otherwise
    integrators = [INDEX[s] for s in INTEGRATORS]
    chain = A[np.ix_(integrators, integrators)]
    if np.any(A[np.ix_(DYNAMIC, integrators)] != 0.0) or np.any(np.linalg.matrix_power(chain, 4) != 0.0):
        raise ValueError("the dynamics depend on position or heading: the four zero eigenvalues are not exact")
    values, vectors = scipy.linalg.eig(A[np.ix_(DYNAMIC, DYNAMIC)])
    position = {i: k for k, i in enumerate(DYNAMIC)}
    found = []
    for value, vector in zip(values, vectors.T):
        weight = {kind: sum(abs(vector[position[INDEX[s]]]) ** 2 for s in states) for kind, states in MODES.items()}
        found.append(Mode(max(weight, key=weight.get), complex(value)))
    return sorted(found, key=lambda m: (list(MODES).index(m.kind), m.value.real, m.value.imag))


def analyse(variants=tuple(VEHICLES), speeds=SPEEDS, parameter_set=PARAMETER_SETS[0]):
    """{variant: [(speed, [Mode])]}."""
    return {name: [(float(U), modes(jacobian(VEHICLES[name](parameter_set=parameter_set), U))) for U in speeds]
            for name in variants}


def largest_real_part(found, kind):
    """The largest real part (1/s) among the ``kind`` modes of ``found``."""
    return max(m.value.real for m in found if m.kind == kind)
