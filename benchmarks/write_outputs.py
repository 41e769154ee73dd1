"""Benchmark: what a run's outputs cost, in this process, on the default dive's result
(60 s at 10 ms, every recorded signal):

  the CSV: cosim's writer (cosim.runner.outputs.write_csv: the shortest text that reads back
      as each double) against numpy.savetxt of the same values ("%.18e"): target <= 1;
  the PNG: the default figure drawn and written (cosim.runner.plots.write_png), matplotlib
      imported and warm beforehand (cosim.runner.plots.prepare, as the run's figure process
      does while the run simulates): target <= 0.2 s.

Each is timed in turn, --repeat rounds after one that is not counted; the medians are printed.
Usage: python benchmarks/write_outputs.py [--repeat N]
"""
import argparse
import statistics
import tempfile
import time
from pathlib import Path

import cosim


def dive_result(ssp=None):
    """The default dive's RunResult (built from the cache unless ``ssp`` is given), no files written."""
    return cosim.run("dive", ssp=ssp, write_files=False)


def measure(result, folder, repeat=3):
    """{"csv", "savetxt", "png": median seconds} of writing ``result`` into ``folder``."""
    import numpy as np

    from cosim.runner import outputs, plots

    plots.prepare()
    values = np.asarray(result.results).view(np.float64).reshape(len(result.results), -1)
    folder = Path(folder)
    cases = {"csv": lambda: outputs.write_csv(result, folder / "dive.csv"),
             "savetxt": lambda: np.savetxt(folder / "dive_savetxt.csv", values, delimiter=","),
             "png": lambda: plots.write_png(folder / "dive.png", result)}
    times = {name: [] for name in cases}
    for round_ in range(repeat + 1):
        for name, case in cases.items():
            started = time.perf_counter()
            case()
            if round_:
                times[name].append(time.perf_counter() - started)
    return {name: statistics.median(seconds) for name, seconds in times.items()}


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=3, help="counted rounds (default 3)")
    args = parser.parse_args()
    result = dive_result()
    with tempfile.TemporaryDirectory() as folder:
        got = measure(result, folder, args.repeat)
    rows, columns = len(result.results), len(result.results.dtype.names)
    print(f"the dive's {rows} rows x {columns} columns")
    print(f"CSV: cosim {got['csv']:.3f} s / numpy.savetxt {got['savetxt']:.3f} s = "
          f"{got['csv'] / got['savetxt']:.2f}   (target <= 1)")
    print(f"PNG (matplotlib warm): {got['png']:.3f} s   (target <= 0.2 s)")


if __name__ == "__main__":
    main()
