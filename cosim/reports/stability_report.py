"""``uuv-cosim stability``: the report of the linear stability analysis (:mod:`cosim.reports.stability`).

Writes ``DIR/stability.md`` (the modes per speed and the findings),
``DIR/stability.csv`` (every eigenvalue) and ``DIR/stability.png``. The
report also runs the paper's open-loop surge (Fig. 13, ``surge_gen2``) through
the FMUs with each variant and a 1 mm/s initial sway, the nonlinear answer to
what the linear one predicts.
"""
import math
from dataclasses import dataclass
from pathlib import Path

from ..runner.runner import run
from .stability import METHOD, MODES, NEUTRAL, VEHICLES, largest_real_part


def _format(value):
    real = round(value.real, 3) or 0.0   # no "-0.000" for a neutral root
    text = "0.000" if real == 0.0 else f"{real:+.3f}"
    if abs(value.imag) < 1e-9:
        return text
    return f"{text} {'+' if value.imag > 0 else '-'} {abs(value.imag):.3f}j"


def _mode_text(found, kind):
    values = [m.value for m in found if m.kind == kind and m.value.imag >= -1e-12]
    return ", ".join(_format(v) for v in values)


def findings(results):
    """Sentences that state what the eigenvalues say, from the numbers."""
    lines = []
    for name, rows in results.items():
        unstable = {}
        for kind in MODES:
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
    import numpy as np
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
             METHOD, "",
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
                                                          for k in MODES)
                             + " |")
        lines.append("")
    path = out_dir / "stability.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    return path
