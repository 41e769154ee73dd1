"""Every built-in scenario's plot: each panel's signal moves more than a reader would notice,
commands are drawn beside their responses, and the title and labels fit the figure."""
import matplotlib
import numpy as np
import pytest

import cosim
from cosim.runner import plots
from cosim.scenario.definition import builtin_names, load

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402 (after the backend is chosen)


@pytest.fixture(scope="module", params=builtin_names())
def run(request, built_ssp):
    name = request.param
    return cosim.run(name, ssp=None if load(name).use else built_ssp)


def _inside(extent, frame):
    return extent.x0 >= frame.x0 - 0.5 and extent.x1 <= frame.x1 + 0.5 and \
        extent.y0 >= frame.y0 - 0.5 and extent.y1 <= frame.y1 + 0.5


def test_every_panel_moves_and_every_text_fits(run):
    panels = plots.default_panels(run)
    assert panels
    for signal in panels:
        panel = plots.panel_for(run, signal)
        assert plots.moves(panel, run.results[signal]), f"{run.scenario.name}: {signal} does not move"
        assert "." not in panel.label.split(" (")[0], f"{run.scenario.name}: raw name as label {panel.label!r}"
    figure = plots.figure(run)
    try:
        figure.canvas.draw()
        renderer = figure.canvas.get_renderer()
        for axis in figure.axes:
            for text in (axis.title, axis.yaxis.label, axis.xaxis.label):
                if text.get_text():
                    assert _inside(text.get_window_extent(renderer), figure.bbox), \
                        f"{run.scenario.name}: {text.get_text()!r} does not fit"
    finally:
        plt.close(figure)


def test_the_commands_are_drawn_beside_the_responses(run):
    names = run.results.dtype.names
    panels = plots.default_panels(run)
    figure = plots.figure(run)
    try:
        for axis, signal in zip(figure.axes, panels):
            command = plots.panel_for(run, signal).command
            if command and command in names:
                drawn = [line.get_ydata() for line in axis.get_lines()]
                scale = plots.panel_for(run, signal).scale
                assert any(np.array_equal(y, run.results[command] * scale) for y in drawn)
    finally:
        plt.close(figure)


def test_a_noise_level_signal_gets_no_panel():
    panel = plots.KNOWN["vehicle.w"]
    assert not plots.moves(panel, np.array([0.0, 1e-6, -1e-6]))       # 1e-4 cm/s: round-off of a hover
    assert plots.moves(panel, np.array([0.0, 0.002]))                  # 0.2 cm/s: a heave
    other = plots.Panel("environment.current_N", "current (m/s)")
    assert not plots.moves(other, np.array([0.1, 0.1 + 1e-12]))
    assert plots.moves(other, np.array([0.1, 0.11]))
