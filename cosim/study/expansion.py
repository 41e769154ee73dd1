"""The runs of a sweep: its spec expanded into grid points x use x seeds x random draws.

The order is fixed (run ids 0, 1, ...) and the random draws repeat from the
spec's seed, so a sweep can be resumed and its rows compared across machines.
"""
import itertools
from dataclasses import dataclass
from typing import Optional


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep: its id, the start values it sets, the variants and the seed."""
    run_id: int
    values: tuple        # ((variable, value, relative), ...)
    use: tuple           # ((block, variant), ...)
    seed: Optional[int]

    @property
    def use_label(self):
        return " ".join(f"{b}={v}" for b, v in self.use) or "default"


def expand(spec):
    """Every run of the spec, in a fixed order (run ids 0, 1, ...): grid points x
    use x seeds x random draws."""
    grid_points = list(itertools.product(*spec.grid.values())) if spec.grid else [()]
    draws = _random_draws(spec)
    runs = []
    for point, use, seed, draw in itertools.product(grid_points, spec.use, spec.seeds or [None], draws):
        values = tuple((v, x, False) for v, x in zip(spec.grid, point)) + draw
        runs.append(RunSpec(len(runs), values, tuple(sorted(use.items())), seed))
    return runs


def _random_draws(spec):
    """One tuple ((target, value, relative), ...) per draw; [()] without [random]."""
    if not spec.random:
        return [()]
    import numpy as np  # only for draws: a grid's sweep process may never need numpy
    names = list(spec.random)
    if spec.sampling == "lhs":
        unit = latin_hypercube(spec.n_random, len(names), spec.random_seed)
    else:
        unit = np.random.default_rng(spec.random_seed).random((spec.n_random, len(names)))
    return [tuple((target, spec.random[name].transform(float(u)), spec.random[name].relative)
                  for name, u in zip(names, row) for target in spec.random[name].targets) for row in unit]


def latin_hypercube(n, d, seed):
    """n points of a Latin hypercube in [0, 1)^d: scipy.stats.qmc.LatinHypercube(d=d,
    seed=seed).random(n) (scrambled, strength 1) written out, the same draws to the bit
    (tests/test_sweep.py), without the 1.4 s that importing scipy.stats costs a sweep."""
    import numpy as np
    rng = np.random.default_rng(seed)
    offsets = rng.uniform(size=(n, d))
    strata = np.tile(np.arange(1, n + 1), (d, 1))
    for column in strata:
        rng.shuffle(column)
    return (strata.T - offsets) / n

