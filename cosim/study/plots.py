"""Plots of a sweep, next to its sweep.csv: one PNG per metric.

* one grid variable: the metric against it, a box per grid value when other
  axes (seeds, draws, variants) repeat it, else a line;
* two grid variables: a heat map of the metric's mean over the other axes;
* a Monte Carlo without a grid: the metric's distribution (histogram, with
  median and 5-95 % band) and its scatter against each drawn variable.

The swept values are numbers in their variables' declared units (the spec as
checked by ``cosim.study.validation.check_values``), and the metrics in the units
their scenario gives them: every axis, colour bar and histogram names its unit. A
metric that is NaN in every run gets no plot and a warning that says why.
"""
import dataclasses
import re
import warnings

from ..errors import ScenarioWarning
from ..runner.figure_process import hand_over
from ..scenario.definition import load as load_scenario
from .files import written_aside

NOT_METRICS = ("run_id", "use", "seed", "status", "error", "notes", "wall_time_s")


def _slug(text):
    return re.sub(r"[^A-Za-z0-9]+", "_", text).strip("_").lower()[:60]


def _numeric(rows, name):
    import numpy as np
    values = []
    for row in rows:
        try:
            values.append(float(row.get(name)))
        except (TypeError, ValueError):
            values.append(np.nan)
    return np.array(values)


def _label(spec, variable):
    """``controller.K_z (deg/m)``: a swept variable (or a metric) with its unit."""
    unit = spec.units.get(variable)
    return f"{variable} ({unit})" if unit else variable


def _with_metric_units(spec):
    """A copy of the spec whose units name its scenario's metrics' units too (for the labels)."""
    units = {m["name"]: m["unit"] for m in load_scenario(spec.scenario).metrics if m.get("unit")}
    return dataclasses.replace(spec, units={**units, **spec.units})


def _why_all_nan(rows, metric):
    """The reason the first row gives for ``metric`` being NaN, or a plain statement."""
    for row in rows:
        for note in str(row.get("notes") or "").split("; "):
            if note.startswith(f"{metric}: "):
                return note[len(metric) + 2:]
    return "no reason recorded"


def plot_sweep(result, out_dir):
    """{f"plot {metric}": path} of the PNGs written into ``out_dir``: drawn by the figure
    process of the sweep's command if it has one (:mod:`cosim.runner.figure_process`,
    which imported matplotlib while the runs went), else here."""
    import numpy as np

    spec = _with_metric_units(result.spec)
    rows = [row for row in result.rows if row.get("status") == "ok"]
    metrics = [c for c in result.columns if c not in NOT_METRICS and c not in spec.variables]
    plotted = {}  # metric -> its PNG
    for metric in metrics:
        if not np.isfinite(_numeric(rows, metric)).any():
            if rows:
                warnings.warn(f"sweep: {metric} is NaN in all {len(rows)} finished runs "
                              f"({_why_all_nan(rows, metric)}): no plot of it", ScenarioWarning, stacklevel=2)
        elif len(spec.grid) in (1, 2) or spec.random:
            plotted[metric] = out_dir / f"sweep_{_slug(metric)}.png"
    if plotted:
        first = next(iter(plotted.values()))  # the file the figure process is judged by
        handed = hand_over(write_pngs, first, spec, rows, plotted)
        try:
            if handed is None or not handed.done():
                write_pngs(first, spec, rows, plotted)
        finally:
            if handed is not None:
                handed.cancel()
    return {f"plot {metric}": path for metric, path in plotted.items()}


def write_pngs(first, spec, rows, plotted):
    """The PNG of each metric of ``rows`` to its path in ``plotted`` ({metric: path}, whose
    first is ``first``), drawn as the spec's grid or random draws call for."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    grid = list(spec.grid)
    for metric, path in plotted.items():
        y = _numeric(rows, metric)
        if len(grid) == 2:
            figure = _heat_map(plt, rows, grid, metric, y, spec)
        elif len(grid) == 1:
            figure = _against_one(plt, rows, grid[0], metric, y, spec)
        else:
            figure = _spread(plt, rows, [d.targets[0] for d in spec.random.values()], metric, y, spec)
        figure.tight_layout()
        with written_aside(path) as aside:
            figure.savefig(aside, dpi=110, format="png")
        plt.close(figure)


def prepare():
    """Import what :func:`write_pngs` draws with and draw once (fonts loaded), for a
    process that is to draw a sweep's plots soon."""
    import io

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axis = plt.subplots(figsize=(1, 1))
    axis.plot([0.0, 1.0], [0.0, 1.0], "o-")
    axis.boxplot([[0.0, 1.0]], positions=[0.5], manage_ticks=False)
    axis.set_title("warm", fontsize=9)
    figure.tight_layout()
    figure.savefig(io.BytesIO(), dpi=110, format="png")
    plt.close(figure)


def _against_one(plt, rows, variable, metric, y, spec):
    import numpy as np
    x = _numeric(rows, variable)
    levels = [float(v) for v in spec.grid[variable]]
    figure, axis = plt.subplots(figsize=(6, 3.5))
    groups = [y[(x == level) & np.isfinite(y)] for level in levels]
    if max(len(g) for g in groups) > 1:
        width = 0.6 * (min(np.diff(sorted(levels))) if len(levels) > 1 else 1.0)
        axis.boxplot([g for g in groups], positions=levels, widths=width, manage_ticks=False)
        axis.plot(levels, [np.median(g) if len(g) else np.nan for g in groups], "o-", alpha=0.6)
    else:
        axis.plot(levels, [g[0] if len(g) else np.nan for g in groups], "o-")
    axis.set_xlabel(_label(spec, variable))
    axis.set_ylabel(_label(spec, metric), fontsize=8)
    axis.grid(True, alpha=0.3)
    axis.set_title(f"{metric} against {variable} ({len(rows)} runs)", fontsize=9)
    return figure


def _heat_map(plt, rows, grid, metric, y, spec):
    import numpy as np
    a_levels, b_levels = ([float(v) for v in spec.grid[g]] for g in grid)
    a, b = _numeric(rows, grid[0]), _numeric(rows, grid[1])
    table = np.full((len(b_levels), len(a_levels)), np.nan)
    for i, bv in enumerate(b_levels):
        for j, av in enumerate(a_levels):
            cell = y[(a == av) & (b == bv) & np.isfinite(y)]
            if cell.size:
                table[i, j] = cell.mean()
    figure, axis = plt.subplots(figsize=(6, 4.5))
    image = axis.imshow(table, origin="lower", aspect="auto", cmap="viridis")
    axis.set_xticks(range(len(a_levels)), [f"{v:g}" for v in a_levels])
    axis.set_yticks(range(len(b_levels)), [f"{v:g}" for v in b_levels])
    for i in range(len(b_levels)):
        for j in range(len(a_levels)):
            text = f"{table[i, j]:.3g}" if np.isfinite(table[i, j]) else "n/a"  # n/a: NaN (e.g. never reached)
            axis.text(j, i, text, ha="center", va="center", fontsize=7,
                      color="w" if np.isfinite(table[i, j]) else "k")
    axis.set_xlabel(_label(spec, grid[0]))
    axis.set_ylabel(_label(spec, grid[1]))
    figure.colorbar(image, ax=axis, label=_label(spec, metric))
    axis.set_title(f"{metric}: mean over the other axes", fontsize=9)
    return figure


def _spread(plt, rows, variables, metric, y, spec):
    import numpy as np
    finite = np.isfinite(y)
    figure, axes = plt.subplots(1, 1 + len(variables), figsize=(3.2 * (1 + len(variables)), 3.2), squeeze=False)
    axes = axes[0]
    axes[0].hist(y[finite], bins=min(30, max(5, finite.sum() // 5)), color="tab:blue", alpha=0.7)
    low, median, high = np.percentile(y[finite], [5, 50, 95])
    axes[0].axvspan(low, high, color="tab:orange", alpha=0.2, label="5-95 %")
    unit = spec.units.get(metric, "")
    axes[0].axvline(median, color="tab:orange", label=f"median {median:.3g} {unit}".rstrip())
    axes[0].set_xlabel(_label(spec, metric), fontsize=8)
    axes[0].set_ylabel("runs")
    axes[0].legend(fontsize=7)
    for axis, variable in zip(axes[1:], variables):
        axis.scatter(_numeric(rows, variable)[finite], y[finite], s=8, alpha=0.6)
        axis.set_xlabel(_label(spec, variable), fontsize=8)
        axis.set_ylabel(_label(spec, metric), fontsize=8)
        axis.grid(True, alpha=0.3)
    figure.suptitle(f"{metric}: {finite.sum()} runs", fontsize=9)
    return figure
