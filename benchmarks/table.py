"""Benchmark: every figure of the README's speed table, measured on this machine and printed
with its goal, the machine's core count and its load before and after.

Whole-process rows run their commands in turn (A, B, A, B, ...) after one warm-up round
that is not counted (it compiles the bytecode, fills the build cache and the page cache),
and give the median of --repeat rounds; the closed-loop rows run benchmarks/closed_loop_dive.py's
four cases, and the outputs rows benchmarks/write_outputs.py's three, in this process, in
turn, and give their medians. The children run on this tree's sources (PYTHONPATH), with
bytecode written to a folder of their own (an installed package has its bytecode;
PYTHONDONTWRITEBYTECODE is dropped) and a build cache of their own (UUV_COSIM_CACHE). The
machine's speed drifts, so only a row's ratio says much.

Usage: python benchmarks/table.py [--repeat N] [--only ROW,...] [--skip ROW,...]
rows: start, run, ssp, loop, outputs, paper, montecarlo, sweep, cache
"""
import argparse
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path[:0] = [str(HERE), str(ROOT)]  # closed_loop_dive, and cosim from this tree

import closed_loop_dive  # noqa: E402
import write_outputs  # noqa: E402

import cosim  # noqa: E402
from cosim.system.cache import CACHE_VARIABLE, cached_build  # noqa: E402

ROWS = ("start", "run", "ssp", "loop", "outputs", "paper", "montecarlo", "sweep", "cache")
SWEEP_SPEC = """scenario = "dive"
stop_time = 30.0
metrics = ["dive: time to 90 % of z_com"]

[grid]
"controller.K_z" = [250.0, 300.0, 350.0, 400.0]
"""


class Children:
    """Whole processes on this tree, each command timed by its wall clock."""

    def __init__(self, scratch):
        self.scratch = scratch
        self.env = {key: value for key, value in os.environ.items() if key != "PYTHONDONTWRITEBYTECODE"}
        self.env.update({"PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])),
                         "PYTHONPYCACHEPREFIX": str(scratch / "bytecode"), CACHE_VARIABLE: str(scratch / "cache")})
        script = Path(sys.executable).with_name("uuv-cosim")
        self.uuv_cosim = [str(script)] if script.exists() else [sys.executable, "-m", "cosim.cli.main"]
        self.cpu = {}

    def seconds(self, command):
        """The wall time of ``command``; its CPU time (user and system) goes to ``self.cpu[command]``."""
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        started = time.perf_counter()
        done = subprocess.run([str(part) for part in command], env=self.env, cwd=self.scratch,
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        elapsed = time.perf_counter() - started
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        if done.returncode != 0:
            raise SystemExit(f"{' '.join(map(str, command))} failed ({done.returncode}): {done.stderr.strip()}")
        used = after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime
        self.cpu.setdefault(tuple(map(str, command)), []).append(used)
        return elapsed

    def cpu_median(self, command):
        """The median CPU time of ``command``'s runs, the warm-up's left out."""
        return statistics.median(self.cpu[tuple(map(str, command))][1:])

    def import_seconds(self, arguments):
        """Seconds the interpreter spent importing while running ``arguments`` (the sum of
        ``python -X importtime``'s self times)."""
        done = subprocess.run([sys.executable, "-X", "importtime", *arguments], env=self.env, cwd=self.scratch,
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, check=True)
        lines = [line.split("|") for line in done.stderr.splitlines() if line.startswith("import time:")]
        return sum(int(line[0].split(":")[1]) for line in lines[1:]) / 1e6  # the first line is the header

    def medians(self, commands, repeat):
        """{name: median seconds} of ``commands`` ({name: argv}) run in turn, after a warm-up round."""
        for command in commands.values():
            self.seconds(command)
        times = {name: [] for name in commands}
        for _ in range(repeat):
            for name, command in commands.items():
                times[name].append(self.seconds(command))
        return {name: statistics.median(values) for name, values in times.items()}


def ecos_binary(scratch):
    """The ecos CLI the ecospy wheel ships (without its executable bit), or None."""
    try:
        import ecospy
    except ImportError:
        return None
    binary = scratch / "ecos"
    shutil.copy2(Path(ecospy.__file__).parent / "binaries" / "ecos", binary)
    binary.chmod(0o755)
    return binary


def start_rows(children, repeat, ssp):
    python = [sys.executable, "-c"]
    commands = {"pass": python + ["pass"], "import": python + ["import cosim"], "help": children.uuv_cosim + ["--help"]}
    got = children.medians(commands, repeat)
    cpu = {name: children.cpu_median(command) for name, command in commands.items()}
    started = {"import": ["-c", "import cosim"], "help": ["-m", "cosim.cli.main", "--help"]}
    imports = {name: statistics.median(children.import_seconds(arguments) for _ in range(repeat))
               for name, arguments in started.items()}
    return [(f"`python -c 'import cosim'`: wall, CPU (`python -c pass`: {got['pass']:.3f} s, {cpu['pass']:.3f} s) "
             "and the imports' total (`-X importtime`)",
             f"{got['import']:.3f} s, {cpu['import']:.3f} s, {imports['import']:.3f} s", "", "< 0.3 s"),
            ("`uuv-cosim --help`: the same", f"{got['help']:.3f} s, {cpu['help']:.3f} s, {imports['help']:.3f} s",
             "", "< 0.3 s")]


def run_rows(children, repeat, ssp):
    out = children.scratch / "runs"
    run = children.uuv_cosim + ["run", "dive", "--overwrite", "--out"]
    got = children.medians({"default": run + [out / "default"], "rebuild": run + [out / "rebuild", "--rebuild"],
                            "libcosim": [sys.executable, HERE / "libcosim_dive.py", ssp]}, repeat)
    return [_ratio_row("`uuv-cosim run dive` (its build from the cache) / the libcosim script on the built `.ssp`",
                       got["default"], got["libcosim"], "<= 0.6"),
            _ratio_row("`uuv-cosim run dive --rebuild` (built afresh) / the libcosim script",
                       got["rebuild"], got["libcosim"], "")]


def ssp_rows(children, repeat, ssp):
    ecos = ecos_binary(children.scratch)
    if ecos is None:
        return [("`uuv-cosim run dive --ssp built.ssp` / `ecos simulate`", "ecospy not installed", "", "<= 0.35")]
    copy = children.scratch / "ecos.ssp"  # ecos writes its CSV beside the .ssp
    shutil.copy2(ssp, copy)
    got = children.medians({
        "ours": children.uuv_cosim + ["run", "dive", "--ssp", ssp, "--overwrite", "--out", children.scratch / "ssp"],
        "ecos": [ecos, "simulate", "--path", copy, "--stepSize", "0.01", "--stopTime", "60", "-l", "warn"]}, repeat)
    return [_ratio_row("`uuv-cosim run dive --ssp built.ssp` / `ecos simulate` on the same `.ssp`",
                       got["ours"], got["ecos"], "<= 0.35")]


def loop_rows(children, repeat, ssp):
    cases = closed_loop_dive.cases(ssp)
    for _, function, arguments in cases:  # warm-up: the FMUs' modules and the loader, once
        function(*arguments)
    times, _ = closed_loop_dive.timed_rounds(cases, repeat)
    a, k, b, c, p = (statistics.median(times[key]) for key in "akbcp")
    stop = closed_loop_dive.STOP_TIME
    return [_ratio_row("`benchmarks/closed_loop_dive.py`: our master / libcosim in one process (a/b)", a, b,
                       "<= 0.4"),
            ("real-time factor of that 60 s dive through the FMUs (a)", f"{stop / a:.1f}x", "", ">= 60x"),
            _ratio_row("a / a with the step kernel off, every FMI call from Python (a/k)", a, k, ""),
            _ratio_row("a / the same models in one Python loop (a/c)", a, c, "<= 1.6"),
            _ratio_row("a / the FMUs' block slaves without FMI, same master rules (a/p)", a, p, "")]


def outputs_rows(children, repeat, ssp):
    """In this process (benchmarks/write_outputs.py): the dive's CSV against numpy.savetxt, its PNG."""
    with tempfile.TemporaryDirectory(dir=children.scratch) as folder:
        got = write_outputs.measure(write_outputs.dive_result(ssp), folder, repeat)
    return [_ratio_row("the dive's CSV (every signal, 6001 rows) / `numpy.savetxt` of the same values",
                       got["csv"], got["savetxt"], "<= 1"),
            ("the dive's PNG, matplotlib imported before (as the run's figure process has it)",
             f"{got['png']:.3f} s", "", "<= 0.2 s")]


def paper_rows(children, repeat, ssp):
    got = children.medians({"paper": children.uuv_cosim + ["paper", "--out", children.scratch / "paper"]}, repeat)
    return [("`uuv-cosim paper`", f"{got['paper']:.1f} s", "", "<= 8 s")]


def montecarlo_rows(children, repeat, ssp):
    command = children.uuv_cosim + ["sweep", "dive_montecarlo", "--workers", "2", "--overwrite",
                                    "--out", children.scratch / "montecarlo"]
    seconds = children.seconds(command)  # 200 runs: one, after the warm-up of the other rows' builds
    return [("`uuv-cosim sweep dive_montecarlo --workers 2` (200 runs, once)", f"{seconds:.0f} s", "", "<= 60 s")]


def sweep_rows(children, repeat, ssp):
    spec = children.scratch / "four_dives.toml"
    spec.write_text(SWEEP_SPEC, encoding="utf-8")
    sweep = children.uuv_cosim + ["sweep", spec, "--overwrite", "--out"]
    got = children.medians({workers: sweep + [children.scratch / f"sweep{workers}", "--workers", workers]
                            for workers in ("1", "2")}, repeat)
    return [("a 4-run 30 s sweep: `--workers 1` / `--workers 2`", f"{got['1']:.2f} / {got['2']:.2f} s",
             f"{got['1'] / got['2']:.2f}x", ">= 1.6x")]


def cache_rows(children, repeat, ssp):
    """In this process: the system from the build cache against built afresh (--rebuild)."""
    times = {"cached": [], "fresh": []}
    os.environ[CACHE_VARIABLE] = str(children.scratch / "cache")
    for _ in range(repeat + 1):  # the first round warms up: not counted
        for name in times:
            with tempfile.TemporaryDirectory(dir=children.scratch) as out:
                started = time.perf_counter()
                cached_build(out, rebuild=name == "fresh")
                times[name].append(time.perf_counter() - started)
    cached, fresh = (statistics.median(times[name][1:]) for name in ("cached", "fresh"))
    return [_ratio_row("the default system from the build cache / built afresh (in one process)", cached, fresh, "")]


def _ratio_row(what, a, b, goal):
    return what, f"{a:.2f} s / {b:.2f} s", f"{a / b:.2f}", goal


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=3, help="counted rounds per row (default 3)")
    parser.add_argument("--only", help=f"rows to measure, of {', '.join(ROWS)}")
    parser.add_argument("--skip", default="", help="rows to leave out (montecarlo takes minutes)")
    args = parser.parse_args()
    chosen = [row for row in (args.only.split(",") if args.only else ROWS) if row not in args.skip.split(",")]
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="uuv_cosim_table_") as scratch:
        children = Children(Path(scratch))
        ssp = cosim.build(Path(scratch) / "built")
        lines = []
        for row in chosen:
            lines += globals()[f"{row}_rows"](children, args.repeat, ssp)
            print(f"... {row} done", file=sys.stderr)
    print(f"{os.cpu_count()} cores; load average {load_before[0]:.2f} before, {os.getloadavg()[0]:.2f} after; "
          f"medians of {args.repeat} rounds\n")
    print("| what | measured | ratio | goal |\n|---|---|---|---|")
    for what, measured, ratio, goal in lines:
        print(f"| {what} | {measured} | {ratio} | {goal} |")


if __name__ == "__main__":
    main()
