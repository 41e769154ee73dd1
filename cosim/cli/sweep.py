"""``uuv-cosim sweep``: a sweep or Monte Carlo study from a spec."""
import signal
import sys
from contextlib import contextmanager
from pathlib import Path

from ..errors import TERMINATION_SIGNALS, SweepInterrupted, SweepStopped
from ..readers import display_name
from ..study.results import CSV_NAME
from ..study.spec import builtin_specs, load_spec
from ..study.sweep import sweep
from .console import EXIT_INTERRUPTED, EXIT_RUN_FAILED

HELP = "run a sweep or Monte Carlo study (built-in name or .toml spec)"


def add_arguments(parser):
    parser.add_argument("spec", help="a sweep spec file, or a built-in: " + ", ".join(builtin_specs()))
    parser.add_argument("--workers", type=int, help="local worker processes (default: one per core)")
    parser.add_argument("--dask", metavar="ADDRESS", help="run on this dask.distributed scheduler instead")
    parser.add_argument("--out", help="output folder (default: out/<spec name>)")
    parser.add_argument("--resume", action="store_true", help="skip the runs already in OUT/sweep.csv")
    parser.add_argument("--overwrite", action="store_true", help="replace an earlier sweep's files in OUT")


def run(args):
    spec = load_spec(args.spec)
    out = Path(args.out) if args.out else Path("out") / (spec.path.stem if spec.path else "sweep")
    with stop_signals_as_ctrl_c() as received:
        try:
            result = sweep(spec, workers=args.workers, client=args.dask, out_dir=out, resume=args.resume,
                           overwrite=args.overwrite, progress=True, names=("--out", "--workers", "--dask"))
        except SweepInterrupted as stopped:
            if not received and stopped.signum != signal.SIGINT:  # a run in this process caught it first
                received.append(stopped.signum)
            print(f"{stopped}{_by(received)}; the finished rows are in {display_name(out / CSV_NAME)}",
                  file=sys.stderr)
            return _interrupted_status(received)
        except KeyboardInterrupt:
            print(f"interrupted{_by(received)} before any run finished", file=sys.stderr)
            return _interrupted_status(received)
        except SweepStopped as failed:
            print(f"error: {display_name(str(failed))}", file=sys.stderr)
            return EXIT_RUN_FAILED
    name = display_name(spec.path.stem) if spec.path else ""
    print(f"sweep {name}: {len(result.rows)} runs, {len(result.failed)} failed")
    for kind, path in result.files.items():
        print(f"  {kind}: {display_name(path)}")
    return 0


@contextmanager
def stop_signals_as_ctrl_c():
    """SIGTERM and SIGHUP handled as Ctrl-C (SIGINT) is, while the sweep runs; yields
    the list of the stop signals received."""
    received = []

    def as_ctrl_c(number, frame):
        received.append(number)
        ctrl_c = signal.getsignal(signal.SIGINT)
        if callable(ctrl_c):        # Python's (KeyboardInterrupt), or a run's stop at its next step
            ctrl_c(signal.SIGINT, frame)
        else:                       # SIGINT ignored (a background job of a script): stop all the same
            raise KeyboardInterrupt

    previous = {number: signal.signal(number, as_ctrl_c) for number in TERMINATION_SIGNALS}
    try:
        yield received
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)


def _by(received):
    return f" by {signal.Signals(received[-1]).name}" if received else ""


def _interrupted_status(received):
    """128 + the signal's number (130 for Ctrl-C)."""
    return 128 + received[-1] if received else EXIT_INTERRUPTED
