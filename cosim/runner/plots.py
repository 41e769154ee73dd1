"""A run's plot: a column of panels against time, chosen by what the scenario is about.

By default a panel is drawn for each signal of :data:`PANELS` that moves by more than
a reader would notice on it (its ``noticeable`` change: 1 mm of depth, 1 cm/s of surge
speed, 0.1 deg of heading, ...), and for each moving signal a metric measures. A panel whose signal has a
command (depth and ``z_com``, heading and ``psi_com``) draws the command beside it
when the run records it. Labels say the quantity and its unit; the title wraps to the
figure's width.
"""
import math
import textwrap
from dataclasses import dataclass
from typing import Optional

from .plan_view import beside

RAD_TO_DEG = 180 / math.pi
FIGURE_WIDTH_IN = 7.0
TITLE_FONT_PT = 9
# a character of the title's font is about 0.6 em wide on average (DejaVu Sans): what fits a line
TITLE_CHARACTERS = int(FIGURE_WIDTH_IN * 72 / (0.6 * TITLE_FONT_PT))
LABEL_CHARACTERS = 24  # a y label's line: what the panel's height holds at 8 pt


@dataclass(frozen=True)
class Panel:
    """A signal as a panel shows it: label with the displayed unit, the factor from the
    recorded unit to it, the smallest change worth a panel (displayed unit), and the
    signal commanding it (drawn beside it), if any."""
    signal: str
    label: str
    scale: float = 1.0
    noticeable: float = 0.0
    command: Optional[str] = None


# the panels a default plot may show, in this order
PANELS = (Panel("vehicle.depth", "depth (cm)", 100.0, 0.1, "controller.z_com"),
          Panel("vehicle.psi", "heading (deg)", RAD_TO_DEG, 0.1, "controller.psi_com"),
          Panel("vehicle.u", "surge speed (m/s)", 1.0, 0.01),
          Panel("vehicle.w", "heave rate (cm/s)", 100.0, 0.1),
          Panel("vehicle.r", "yaw rate (deg/s)", RAD_TO_DEG, 0.1),
          Panel("vehicle.theta", "pitch (deg)", RAD_TO_DEG, 0.1),
          Panel("vehicle.phi", "roll (deg)", RAD_TO_DEG, 0.1),
          Panel("controller.Phi_bias_LF", "stroke bias, left front fin (deg)", 1.0, 1.0),
          Panel("controller.kappa_LF", "curvature, left front fin (1)", 1.0, 1e-3),
          Panel("controller.kappa_RF", "curvature, right front fin (1)", 1.0, 1e-3))
KNOWN = {panel.signal: panel for panel in PANELS}
# a signal of no known panel moves when its range exceeds this fraction of its size (round-off is ~1e-15)
RELATIVE_NOISE = 1e-6


def panel_for(result, signal):
    """The :class:`Panel` of ``signal``: a known one, else its description and unit."""
    if signal in KNOWN:
        return KNOWN[signal]
    return Panel(signal, result.label(signal))


def moves(panel, values):
    """Whether the recorded ``values`` change by more than a reader could notice
    (a known panel) or by more than round-off relative to their size (any other)."""
    import numpy as np
    shown = np.asarray(values, dtype=float) * panel.scale
    change = float(np.ptp(shown)) if shown.size else 0.0
    if panel.noticeable:
        return change >= panel.noticeable
    return change > RELATIVE_NOISE * float(np.max(np.abs(shown)))


def default_panels(result):
    """The :data:`PANELS` signals that move in this run, then the metrics' signals that move."""
    data = result.results
    names = [p.signal for p in PANELS if p.signal in data.dtype.names and moves(p, data[p.signal])]
    for metric in result.scenario.metrics:
        signal = metric["signal"]
        if signal not in names and signal in data.dtype.names and moves(panel_for(result, signal), data[signal]):
            names.append(signal)
    return names or [n for n in ("vehicle.depth",) if n in data.dtype.names]


def title(result):
    """The scenario's name and description (as run), and its variants, wrapped to the figure's width."""
    text = f"{result.scenario.name}: {result.scenario.description}"
    if result.variants_label != "default":
        text += f" [{result.variants_label}]"
    return "\n".join(textwrap.wrap(text, TITLE_CHARACTERS))


def figure(result, panels=None):
    """The matplotlib figure of :func:`plot` (the caller closes it)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = result.results
    rows = [panel_for(result, name) for name in panels or default_panels(result)]
    heading = title(result)
    lines = heading.count("\n") + 1
    made, axes = plt.subplots(len(rows), 1, figsize=(FIGURE_WIDTH_IN, 1.0 + 0.16 * lines + 1.5 * len(rows)),
                              sharex=True, squeeze=False)
    axes = axes[:, 0]
    for axis, panel in zip(axes, rows):
        _draw(axis, panel, data)
        if not (panel.command and panel.command in data.dtype.names):
            _draw_targets(axis, panel, result.scenario.metrics)
    axes[-1].set_xlabel("time (s)")
    axes[0].set_title(heading, fontsize=TITLE_FONT_PT)
    made.tight_layout()
    beside(made, result)  # a mission's plan view, when the run flew one
    return made


def _draw(axis, panel, data):
    """One panel: the signal, its command (dashed) when recorded, a still signal shown flat."""
    import numpy as np
    values = data[panel.signal] * panel.scale
    axis.plot(data["time"], values, label="response")
    if panel.command and panel.command in data.dtype.names:
        axis.plot(data["time"], data[panel.command] * panel.scale, "--", color="tab:orange",
                  label="command", drawstyle="steps-post")
        axis.legend(fontsize=7, loc="best")
    if np.ptp(values) < 1e-6:  # a signal that stays put (asked for): show it flat, not its round-off
        middle = float(np.mean(values))
        axis.set_ylim(middle - 1.0, middle + 1.0)
    axis.set_ylabel("\n".join(textwrap.wrap(panel.label, LABEL_CHARACTERS)), fontsize=8)
    axis.grid(True, alpha=0.3)
    if panel.signal == "vehicle.depth":
        axis.invert_yaxis()


def _draw_targets(axis, panel, metrics):
    """The targets the metrics measure the panel's signal against (dotted), when no command is drawn."""
    targets = sorted({m["target"] for m in metrics if m["signal"] == panel.signal and "target" in m})
    for number, target in enumerate(targets):
        axis.axhline(target * panel.scale, linestyle=":", color="tab:orange",
                     label="target" if number == 0 else None)
    if targets:
        axis.legend(fontsize=7, loc="best")


def plot(result, path, panels=None):
    """A column of recorded signals against time: ``panels`` (names), else the defaults."""
    import matplotlib.pyplot as plt

    made = figure(result, panels)
    made.savefig(path, dpi=110)
    plt.close(made)
    return path
