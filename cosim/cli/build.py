"""``uuv-cosim build``: the FMUs and the .ssp."""
import sys
from pathlib import Path

from ..files import WriteFailed
from ..runner.outputs import check_output_folder
from ..system.packaging import build
from .console import EXIT_RUN_FAILED, FMI_HELP

HELP = "build the FMUs and the .ssp"


def add_arguments(parser):
    parser.add_argument("--out", default="out/build", help="output folder (default: out/build)")
    parser.add_argument("--use", action="append", metavar="BLOCK=VARIANT",
                        help="block variant or path to your own .fmu (repeatable); the .ssp gets that combination")
    parser.add_argument("--fmi", action="append", metavar="VERSION|BLOCK=VERSION", help=FMI_HELP)


def run(args):
    check_output_folder(args.out, "--out")
    try:
        path = build(Path(args.out), use=args.use, fmi=args.fmi)
    except OSError as error:  # a full disk: each archive is renamed into place only when whole
        print(f"error: {error if isinstance(error, WriteFailed) else f'{args.out}: {error.strerror or error}'}; "
              f"the archives already in {args.out} are whole (earlier ones, or this build's)", file=sys.stderr)
        return EXIT_RUN_FAILED
    print(f"built {path} and the FMUs in {Path(args.out) / 'fmus'}")
    return 0
