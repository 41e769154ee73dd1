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

from .figure_process import hand_over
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


# The layout, in inches, fixed rather than measured (tight_layout draws every text to measure
# it, which costs more than the plot): a y label wraps at LABEL_CHARACTERS to at most three
# 8 pt lines beside 8 pt tick labels, which LEFT_IN holds; the title gets a line per line.
PANEL_IN, GAP_IN, LEFT_IN, RIGHT_IN, BOTTOM_IN, TOP_IN = 1.5, 0.12, 1.0, 0.15, 0.5, 0.15
TITLE_LINE_IN = 1.25 * TITLE_FONT_PT / 72
DPI = 110
TICKS = 5  # at most, on a panel's axis
# PNG compression: level 1 of zlib writes a plot of lines and flat colours in a fraction of the
# time of the default 6, the file a few tens of per cent larger
PNG_OPTIONS = {"compress_level": 1}


@dataclass(frozen=True)
class Row:
    """One row of the figure: its height (in) and ``draw(axis)``; ``against_time``: the
    row plots against time, so that it shares the time axis with the others."""
    height: float
    draw: object
    against_time: bool = True


def rows(result, panels=None):
    """The figure's rows, top to bottom: a row per time panel (``panels``, else the defaults)."""
    data, metrics = result.results, result.scenario.metrics
    chosen = [panel_for(result, name) for name in panels or default_panels(result)]
    made = [Row(PANEL_IN, lambda axis, panel=panel: _draw(axis, panel, data, metrics)) for panel in chosen]
    # a row of another kind (a mission's plan view) joins here, as Row(height, draw, against_time=False)
    return made


def figure(result, panels=None):
    """The matplotlib figure of :func:`plot`: a column of :func:`rows` under the title,
    laid out by hand, on the Agg canvas (no window, no pyplot)."""
    import matplotlib

    # the title where it is put, not moved clear of tick labels at every draw: none are above it
    with matplotlib.rc_context({"axes.titley": 1.0}):
        return _figure(result, rows(result, panels))


def _figure(result, stack):
    """The figure of ``stack`` (:func:`rows`) under the title."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator

    heading = title(result)
    top = TOP_IN + TITLE_LINE_IN * (heading.count("\n") + 1)
    height = top + sum(row.height for row in stack) + GAP_IN * (len(stack) - 1) + BOTTOM_IN
    made = Figure(figsize=(FIGURE_WIDTH_IN, height), dpi=DPI)
    FigureCanvasAgg(made)
    width = 1 - (LEFT_IN + RIGHT_IN) / FIGURE_WIDTH_IN
    y, time_axis, axes = height - top, None, []
    for row in stack:
        y -= row.height
        axis = made.add_axes((LEFT_IN / FIGURE_WIDTH_IN, y / height, width, row.height / height),
                             sharex=time_axis if row.against_time else None)
        if row.against_time:
            time_axis = time_axis or axis
        axis.tick_params(labelsize=8)
        axis.yaxis.set_major_locator(MaxNLocator(TICKS))  # a tick costs a few ms to make and draw
        axis.xaxis.set_major_locator(MaxNLocator(TICKS))
        row.draw(axis)
        axes.append(axis)
        y -= GAP_IN
    time_axes = [axis for axis, row in zip(axes, stack) if row.against_time]
    for axis in time_axes[:-1]:
        axis.tick_params(labelbottom=False)
    if time_axes:
        time_axes[-1].set_xlabel("time (s)", fontsize=8)
    axes[0].set_title(heading, fontsize=TITLE_FONT_PT)
    beside(made, result)  # a mission's plan view, when the run flew one
    return made


def _draw(axis, panel, data, metrics):
    """One panel: the signal, its command (dashed) when recorded, else the metrics' targets;
    a still signal shown flat."""
    import numpy as np

    time = data["time"]
    values = data[panel.signal] * panel.scale
    axis.plot(time, values, label="response", linewidth=1.0)
    if panel.command and panel.command in data.dtype.names:
        axis.plot(time, data[panel.command] * panel.scale, "--", color="tab:orange",
                  label="command", drawstyle="steps-post", linewidth=1.0)
    else:
        _draw_targets(axis, panel, metrics)
    if axis.get_legend_handles_labels()[0][1:]:
        axis.legend(fontsize=7, loc=_legend_corner(values, panel.signal == "vehicle.depth"))
    if np.ptp(values) < 1e-6:  # a signal that stays put (asked for): show it flat, not its round-off
        middle = float(np.mean(values))
        axis.set_ylim(middle - 1.0, middle + 1.0)
    axis.set_ylabel("\n".join(textwrap.wrap(panel.label, LABEL_CHARACTERS)), fontsize=8)
    axis.grid(True, alpha=0.3)
    if len(time) > 1:
        axis.set_xlim(time[0], time[-1])
    if panel.signal == "vehicle.depth":
        axis.invert_yaxis()


def _legend_corner(values, inverted):
    """The right-hand corner the response leaves free at its end (matplotlib's "best" tries
    every position against every point, which on a long run costs more than the plot):
    "lower right" when the response ends in the upper half of its range, else "upper right"."""
    import numpy as np

    low, high = float(np.min(values)), float(np.max(values))
    upper_half = values[-1] >= (low + high) / 2
    return "lower right" if upper_half != inverted else "upper right"


def _draw_targets(axis, panel, metrics):
    """The targets the metrics measure the panel's signal against (dotted), when no command is drawn."""
    targets = sorted({m["target"] for m in metrics if m["signal"] == panel.signal and "target" in m})
    for number, target in enumerate(targets):
        axis.axhline(target * panel.scale, linestyle=":", color="tab:orange",
                     label="target" if number == 0 else None)


def plot(result, path, panels=None):
    """A column of recorded signals against time: ``panels`` (names), else the defaults."""
    drawing = start_plot(result, path, panels)
    try:
        drawing.finish()
    finally:
        drawing.cancel()
    return path


def start_plot(result, path, panels=None):
    """:func:`plot`, begun: by the run's figure process if it has one, which draws while the
    caller goes on (:mod:`cosim.runner.figure_process`). The caller then calls ``finish()``
    (the file is written when it returns: drawn here if the figure process did not) and, in
    any case, ``cancel()``, which stops a figure process still drawing (a no-op after finish)."""
    return _Drawing(hand_over(write_png, path, result, panels), path, result, panels)


class _Drawing:
    def __init__(self, handed, path, result, panels):
        self.handed, self.path, self.result, self.panels = handed, path, result, panels

    def finish(self):
        if self.handed is None or not self.handed.done():
            write_png(self.path, self.result, self.panels)

    def cancel(self):
        if self.handed is not None:
            self.handed.cancel()


def write_png(path, result, panels=None):
    """:func:`figure` written to ``path`` as a PNG."""
    figure(result, panels).savefig(path, format="png", pil_kwargs=PNG_OPTIONS)


def prepare():
    """Import what :func:`figure` draws with and draw once (fonts loaded), for a process
    that is to draw a figure soon."""
    import io

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    made = Figure(figsize=(1, 1), dpi=DPI)
    FigureCanvasAgg(made)
    axis = made.add_subplot()
    axis.plot([0.0, 1.0], [0.0, 1.0], label="response")
    axis.legend(fontsize=7)
    axis.set_title("warm", fontsize=TITLE_FONT_PT)
    made.savefig(io.BytesIO(), format="png", pil_kwargs=PNG_OPTIONS)
