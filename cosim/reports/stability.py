"""``uuv-cosim stability``: linear stability of the vehicle variants in steady surge.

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

Writes ``DIR/stability.md`` (the modes per speed and the findings),
``DIR/stability.csv`` (every eigenvalue) and ``DIR/stability.png``. The
report also runs the paper's open-loop surge (Fig. 13, ``surge_gen2``) through
the FMUs with each variant and a 1 mm/s initial sway, the nonlinear answer to
what the linear one predicts.
"""
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.linalg

from fmus.vehicle.model import STATE_NAMES, Vehicle
from fmus.vehicle.model_6dof_full import FullVehicle

VEHICLES = {"6dof": Vehicle, "6dof_full": FullVehicle}
MODES = {"surge": ("u",), "heave-pitch": ("w", "q", "theta"), "sway-yaw": ("v", "r"), "roll": ("p", "phi")}
INTEGRATORS = ("x", "y", "z", "psi")
INDEX = {name: i for i, name in enumerate(STATE_NAMES)}
DYNAMIC = [INDEX[s] for s in STATE_NAMES if s not in INTEGRATORS]
SPEEDS = np.round(np.linspace(0.0, 1.2, 25), 10)
STEP = 1e-6    # central-difference step on every state (m, rad, m/s, rad/s)
NEUTRAL = 1e-6  # |Re lambda| below this (1/s) counts as neutral: the differences' round-off is near 1e-9


@dataclass
class Mode:
    """One eigenvalue and the mode its eigenvector belongs to."""
    kind: str
    value: complex


def trim(vehicle, speed):
    """(state, tau) of the straight level run at u = speed (m/s) in still water."""
    state = np.zeros(12)
    state[INDEX["u"]] = speed
    tau = np.zeros(6)
    tau = vehicle.M @ -vehicle.accelerations(state[:6], state[6:], tau)   # the force that makes nu' = 0
    if np.max(np.abs(tau[1:])) > 1e-9 * max(1.0, abs(tau[0])):
        raise ValueError(f"the straight run at u = {speed} m/s needs more than a surge force: tau = {tau}")
    return state, tau


def jacobian(vehicle, speed):
    """A = df/dx (12, 12) at the trim of ``speed``: central differences, Richardson-extrapolated.

    The quadratic drag c |v| v has a kink in its second derivative at v = 0, where the
    trim sits: a central difference of step h sees a false linear damping c h there.
    That error is exactly linear in h, so 2 D(h) - D(2 h) removes it (and keeps the
    smooth terms' error at O(h^2))."""
    state, tau = trim(vehicle, speed)
    current = np.zeros(3)

    def central(step):
        A = np.zeros((12, 12))
        for i in range(12):
            dx = np.zeros(12)
            dx[i] = step
            A[:, i] = (vehicle.derivatives(state + dx, tau, current)
                       - vehicle.derivatives(state - dx, tau, current)) / (2 * step)
        return A

    return 2.0 * central(STEP) - central(2.0 * STEP)


def modes(A):
    """The eight eigenvalues of A's dynamic part as Modes, each named by the states its
    eigenvector lives in (ValueError if anything depended on x, y, z or psi)."""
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


def analyse(variants=tuple(VEHICLES), speeds=SPEEDS, parameter_set="gen2"):
    """{variant: [(speed, [Mode])]}."""
    return {name: [(float(U), modes(jacobian(VEHICLES[name](parameter_set=parameter_set), U))) for U in speeds]
            for name in variants}


def largest_real_part(found, kind):
    return max(m.value.real for m in found if m.kind == kind)


def _format(value):
    real = round(value.real, 3) or 0.0   # no "-0.000" for a neutral root
    text = "0.000" if real == 0.0 else f"{real:+.3f}"
    if abs(value.imag) < 1e-9:
        return text
    return f"{text} {'+' if value.imag > 0 else '-'} {abs(value.imag):.3f}j"


def _mode_text(found, kind):
    values = [m.value for m in found if m.kind == kind and m.value.imag >= -1e-12]
    return ", ".join(_format(v) for v in values)


def growth_rates(results):
    """{variant: {kind: (slope of the largest real part against U for U > 0, 1/m)}}: the
    Munk and lift terms all scale with U, so an unstable real root grows like a U."""
    rates = {}
    for name, rows in results.items():
        rates[name] = {}
        for kind in ("heave-pitch", "sway-yaw", "roll", "surge"):
            moving = [(U, largest_real_part(found, kind)) for U, found in rows if U > 0]
            rates[name][kind] = max(value / U for U, value in moving)
    return rates


def findings(results):
    """Sentences that state what the eigenvalues say, from the numbers."""
    lines = []
    for name, rows in results.items():
        unstable = {}
        for kind in ("surge", "heave-pitch", "sway-yaw", "roll"):
            above = [U for U, found in rows if largest_real_part(found, kind) > NEUTRAL]
            neutral = [U for U, found in rows if abs(largest_real_part(found, kind)) <= NEUTRAL]
            unstable[kind] = (above, neutral)
        parts = []
        for kind, (above, neutral) in unstable.items():
            if above:
                worst = max((largest_real_part(found, kind), U) for U, found in rows)
                ratios = [largest_real_part(found, kind) / U for U, found in rows if U in above]
                if len(above) == len(rows) - 1 and max(ratios) - min(ratios) <= 0.01 * max(ratios):
                    # every term that drives it scales with U: a fixed growth per metre travelled
                    parts.append(f"{kind} unstable at every speed U > 0 with Re lambda = {ratios[-1]:.3f} U "
                                 f"(a real root, doubling every {math.log(2) / ratios[-1]:.2f} m travelled; "
                                 f"{worst[0]:+.3f} 1/s at {worst[1]:g} m/s, doubling in "
                                 f"{math.log(2) / worst[0]:.2f} s)")
                else:
                    parts.append(f"{kind} unstable from {min(above):g} m/s (largest Re lambda {worst[0]:+.3f} 1/s "
                                 f"at {worst[1]:g} m/s, doubling time {math.log(2) / worst[0]:.2f} s)")
            elif len(neutral) == len(rows):
                parts.append(f"{kind} neutral at every speed (a zero real part)")
            elif neutral:
                parts.append(f"{kind} stable for U > 0, neutral at {', '.join(f'{U:g}' for U in neutral)} m/s")
            else:
                parts.append(f"{kind} stable at every speed")
        lines.append(f"- `{name}`: " + "; ".join(parts) + ".")
    return lines


@dataclass
class SurgeRun:
    """The open-loop full-forward run of Fig. 13 from a small initial sway, through the FMUs."""
    variant: str
    initial_sway: float        # m/s
    heading_10deg_time: float  # s until |psi| first exceeds 10 deg (nan: never)
    final_speed: float         # m/s, mean u over the last 10 s
    final_yaw_rate: float      # deg/s, mean r over the last 10 s


def perturbed_surge(variants=tuple(VEHICLES), initial_sway=1e-3):
    """[SurgeRun]: surge_gen2 (kappa = 1 on all fins, 60 s) with vehicle.v0 = initial_sway."""
    from ..runner.api import run
    runs = []
    for name in variants:
        data = run("surge_gen2", use={"vehicle": name}, overrides={"vehicle.v0": initial_sway},
                   write_files=False).results
        t, psi = data["time"], np.degrees(data["vehicle.psi"])
        late = t >= t[-1] - 10.0
        beyond = np.nonzero(np.abs(psi) > 10.0)[0]
        runs.append(SurgeRun(name, initial_sway, float(t[beyond[0]]) if beyond.size else float("nan"),
                             float(data["vehicle.u"][late].mean()),
                             float(np.degrees(data["vehicle.r"][late].mean()))))
    return runs


def surge_lines(runs):
    lines = ["| vehicle | initial sway | heading beyond 10 deg after | speed, last 10 s | yaw rate, last 10 s |",
             "|---|---|---|---|---|"]
    for r in runs:
        when = "never" if math.isnan(r.heading_10deg_time) else f"{r.heading_10deg_time:.2f} s"
        lines.append(f"| `{r.variant}` | {1000 * r.initial_sway:g} mm/s | {when} | {r.final_speed:.3f} m/s | "
                     f"{r.final_yaw_rate:+.2f} deg/s |")
    return lines


def write_csv(results, path):
    with open(path, "w", encoding="utf-8") as file:
        file.write("variant,speed_m_per_s,mode,real_1_per_s,imag_1_per_s\n")
        for name, rows in results.items():
            for U, found in rows:
                for m in found:
                    file.write(f"{name},{U:g},{m.kind},{m.value.real:.9g},{m.value.imag:.9g}\n")
    return path


def plot(results, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = {"surge": "tab:gray", "heave-pitch": "tab:blue", "sway-yaw": "tab:red", "roll": "tab:green"}
    figure, axes = plt.subplots(1, len(results), figsize=(6.0 * len(results), 3.8), sharey=True, squeeze=False)
    for axis, (name, rows) in zip(axes[0], results.items()):
        for kind, colour in colours.items():
            speeds, reals = [], []
            for U, found in rows:
                for m in found:
                    if m.kind == kind:
                        speeds.append(U)
                        reals.append(m.value.real)
            axis.plot(speeds, reals, "o", ms=3, color=colour, label=kind)
        axis.axhline(0.0, color="k", lw=0.8)
        axis.axhspan(0.0, 2.0, color="tab:red", alpha=0.06)
        # linear near zero, where stability is decided; logarithmic for the fast, damped roots
        axis.set_yscale("symlog", linthresh=1.0)
        axis.set_ylim(-60.0, 2.0)
        axis.set_title(f"vehicle={name}: Re(lambda) of the 12-state Jacobian (shaded: unstable)", fontsize=9)
        axis.set_xlabel("steady surge speed U (m/s)")
        axis.grid(True, alpha=0.3)
    axes[0][0].set_ylabel("real part of eigenvalue (1/s), symlog")
    axes[0][0].legend(fontsize=8, loc="upper right", ncol=4)  # the default has nothing above zero
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


def report(results, out_dir, surge_runs=()):
    """Write stability.md, stability.csv and stability.png in ``out_dir``; returns the .md path."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    figure = plot(results, out_dir / "stability.png")
    write_csv(results, out_dir / "stability.csv")
    lines = ["# Linear stability of the vehicle in steady surge", "",
             __doc__.split("\n\n")[1].replace("\n", " "), "",
             "## Findings", ""] + findings(results) + ["", f"![eigenvalues against speed]({figure.name})", ""]
    if surge_runs:
        lines += ["## The open-loop surge of Fig. 13 from a 1 mm/s sway (through the FMUs)", "",
                  "`surge_gen2` (all fins at kappa = 1 for 60 s, no controller) with `vehicle.v0` set. The "
                  "paper's run starts exactly straight, and mirror symmetry keeps it straight whatever the "
                  "eigenvalues; a small sway shows what they mean.", ""] + surge_lines(surge_runs) + [""]
    for name, rows in results.items():
        lines += [f"## vehicle={name}", "",
                  "| U (m/s) | surge | heave-pitch | sway-yaw | roll |", "|---|---|---|---|---|"]
        for U, found in rows:
            if round(U / 0.1, 6) % 1 == 0:  # every 0.1 m/s in the table; all 25 speeds in the CSV
                lines.append(f"| {U:.1f} | " + " | ".join(_mode_text(found, k)
                                                          for k in ("surge", "heave-pitch", "sway-yaw", "roll"))
                             + " |")
        lines.append("")
    path = out_dir / "stability.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    return path
