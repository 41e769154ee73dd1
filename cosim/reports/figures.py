"""Figures for the documentation that are not paper figures: ``python -m cosim.reports.figures``."""
import sys

from fmus.fins.model_flapping import FlappingFins

from .checkout import require_source_tree
from .stability import analyse
from .stability_report import plot


def flapping_thrust(path, kappa=1.0, U=0.0, cycles=2):
    """One fin's (LF) thrust over ``cycles`` stroke cycles against its cycle average."""
    import matplotlib
    import numpy as np
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fins = FlappingFins()
    period = 1.0 / fins.params["f_gait"]
    t = np.linspace(0.0, cycles * period, 400)
    thrust = [fins.fin_forces_over([0.0] * 4, [kappa] * 4, U, ti, 0.0)[0][0] for ti in t]
    mean = fins.fin_forces([0.0] * 4, [kappa] * 4, U)[0][0]
    figure, axis = plt.subplots(figsize=(6.4, 3.2))
    axis.plot(t, thrust, label="flapping fins, LF thrust")
    axis.axhline(mean, color="k", linestyle="--", label=f"cycle average = quasi-steady ({mean:.2f} N)")
    axis.set_xlabel("time (s)")
    axis.set_ylabel("thrust (N)")
    axis.set_title(f"Forward gait at {fins.params['f_gait']:g} Hz, kappa = {kappa:g}, U = {U:g} m/s "
                   "(shape after the paper's Fig. 5)", fontsize=9)
    axis.grid(True, alpha=0.3)
    axis.legend(fontsize=8)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


def main(argv=None):
    figures = require_source_tree("python -m cosim.reports.figures") / "docs" / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    print(flapping_thrust(figures / "flapping_thrust.png"))
    print(plot(analyse(), figures / "stability.png"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
