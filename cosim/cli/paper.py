"""``uuv-cosim paper``: every paper run, the report and its figures."""
import sys
import tempfile
from pathlib import Path

from ..errors import Interrupted, RunError
from ..files import written_aside
from ..progress import progress_reporter
from ..reports.paper import report, report_pool, run_report, table
from ..runner.outputs import check_output_folder
from ..system.cache import cached_build
from .console import EXIT_RUN_FAILED, REBUILD_HELP


def add_arguments(parser):
    parser.add_argument("--out", default="out/paper", help="report folder (default: out/paper)")
    parser.add_argument("--check", action="store_true", help="exit 1 if a number is outside its tolerance")
    parser.add_argument("--workers", type=int, help="local worker processes (default: one per core)")
    parser.add_argument("--use", action="append", metavar="BLOCK=VARIANT",
                        help="run the paper's runs with a block variant, e.g. vehicle=6dof_full (repeatable); "
                             "the tolerances stay the paper's")
    parser.add_argument("--rebuild", action="store_true", help=REBUILD_HELP)


def run(args):
    check_output_folder(args.out, "--out")  # before the runs, not after them
    with report_pool(args.workers) as pool, tempfile.TemporaryDirectory() as tmp:  # workers start as we build
        ssp = cached_build(Path(tmp), use=args.use, rebuild=args.rebuild).ssp
        try:
            results, spread = run_report(ssp, progress_reporter("run"), workers=args.workers, pool=pool)
        except RunError as error:
            if isinstance(error, Interrupted):
                raise
            print(f"error: {error}", file=sys.stderr)
            return EXIT_RUN_FAILED
    write_failed = False
    try:
        with written_aside(args.out) as staging:  # renamed into place when every file is complete
            path, ok = report(results, staging, spread, args.use)
        path = Path(args.out) / path.relative_to(staging)
    except OSError as error:  # the runs are done: keep their report
        fallback = Path(tempfile.mkdtemp(prefix="uuv_cosim_paper_"))
        failed = Path(args.out) / Path(error.filename).name if error.filename else Path(args.out)
        print(f"error: could not write {failed} ({error.strerror or error}); the report is in {fallback} "
              f"and {args.out} is as it was", file=sys.stderr)
        path, ok = report(results, fallback, spread, args.use)
        write_failed = True
    print(table(results)[0])
    print(f"report: {path}")
    if args.check and not ok:
        print("error: some numbers are outside their tolerance", file=sys.stderr)
        return EXIT_RUN_FAILED
    return EXIT_RUN_FAILED if write_failed else 0
