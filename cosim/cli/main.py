"""The ``uuv-cosim`` console script: the parser tree of every command, and one place
that turns errors into exit statuses."""
import argparse
import re
import sys
import warnings as python_warnings

from ..errors import Interrupted, OutputError, ScenarioError, SweepError, SystemDescriptionError, VariantError
from ..runner.outputs import package_version
from . import build, derive, listing, modelcard, paper, run, show, stability, sweep
from .console import EXIT_BAD_INPUT, EXIT_INTERRUPTED, show_warning

# command name -> module (HELP, add_arguments, run), in the order `--help` lists them
COMMANDS = {"run": run, "sweep": sweep, "build": build, "show": show, "list": listing, "derive": derive,
            "paper": paper, "stability": stability, "modelcard": modelcard}
BAD_INPUT = (ScenarioError, SystemDescriptionError, VariantError, OutputError, SweepError)


def parser():
    """The argparse tree: ``uuv-cosim COMMAND [options]``."""
    top = argparse.ArgumentParser(prog="uuv-cosim",
                                  description="Gen2 four-fin UUV as FMI co-simulation FMUs, run from SSP.")
    top.add_argument("--version", action="version", version=f"uuv-cosim {package_version()}")
    commands = top.add_subparsers(dest="command", required=True)
    for name, module in COMMANDS.items():
        command = commands.add_parser(name, help=module.HELP, description=module.__doc__.split("\n")[0])
        module.add_arguments(command)
        command.set_defaults(handler=module.run)
    return top


def main(argv=None):
    """The console script: exit 0 on success, 2 for bad input, 1 for a run that
    failed, 130 when interrupted (Ctrl-C); every error is one line on stderr."""
    python_warnings.showwarning = show_warning
    try:
        args = parser().parse_args(sys.argv[1:] if argv is None else list(argv))
        return args.handler(args)
    except BAD_INPUT as error:
        message = str(error)
        if isinstance(error, VariantError):  # the API's argument names are the CLI's flags here
            message = re.sub(r"^(use|fmi) ", r"--\1 ", message)
        print(f"error: {message}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Interrupted as error:
        print(str(error), file=sys.stderr)
        return EXIT_INTERRUPTED
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
