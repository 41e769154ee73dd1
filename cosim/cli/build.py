"""``uuv-cosim build``: the FMUs and the .ssp."""
import sys
from pathlib import Path

from ..catalog import PARAMETER_SETS, parse_fmi
from ..files import WriteFailed
from ..fmu.portable import PYTHON_CHOICES
from ..master.execution import Execution
from ..runner.outputs import check_output_folder
from ..system.container import SYSTEM_FMU_NAME, build_system_fmu, container_fmi_version
from ..system.packaging import build
from ..system.ssd import load_system
from .console import EXIT_RUN_FAILED, FMI_HELP


def add_arguments(parser):
    parser.add_argument("--out", default="out/build", help="output folder (default: out/build)")
    parser.add_argument("--use", action="append", metavar="BLOCK=VARIANT",
                        help="block variant or path to your own .fmu (repeatable); the .ssp gets that combination")
    parser.add_argument("--fmi", action="append", metavar="VERSION|BLOCK=VERSION", help=FMI_HELP)
    parser.add_argument("--system-fmu", action="store_true",
                        help=f"also write DIR/{SYSTEM_FMU_NAME}: the closed loop as one co-simulation FMU "
                             "(FMI 3.0 when every block is, else FMI 2.0)")
    parser.add_argument("--python", default=PYTHON_CHOICES[0], choices=PYTHON_CHOICES,
                        help="bundled (default): each FMU carries its own CPython and runs on a machine with no "
                             "Python; system: lean FMUs that use a Python on the machine they run on")
    parser.add_argument("--parameter-set", default=PARAMETER_SETS[0], choices=PARAMETER_SETS,
                        help=f"the start values of {SYSTEM_FMU_NAME}'s parameters (default: {PARAMETER_SETS[0]})")


def run(args):
    check_output_folder(args.out, "--out")
    try:
        path = build(Path(args.out), use=args.use, fmi=args.fmi, python=args.python)
        print(f"built {path} and the FMUs in {Path(args.out) / 'fmus'}")
        if args.system_fmu:
            system_fmu = build_system_fmu(path, Path(args.out), gauss_seidel_order(path),
                                          parameter_set=args.parameter_set,
                                          fmi_version=container_fmi_version(parse_fmi(args.fmi)))
            print(f"built {system_fmu}: the closed loop as one FMU")
    except OSError as error:  # a full disk: each archive is renamed into place only when whole
        print(f"error: {error if isinstance(error, WriteFailed) else f'{args.out}: {error.strerror or error}'}; "
              f"the archives already in {args.out} are whole (earlier ones, or this build's)", file=sys.stderr)
        return EXIT_RUN_FAILED
    return 0


def gauss_seidel_order(ssp):
    """Our master's Gauss-Seidel stepping order of the .ssp: the one the single FMU steps in."""
    execution = Execution(load_system(ssp))
    try:
        execution.instantiate()
        return list(execution.algorithm.order)
    finally:
        execution.terminate()
