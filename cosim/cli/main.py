"""The ``uuv-cosim`` console script: the parser tree of every command, and one place
that turns errors into exit statuses."""
import argparse
import contextlib
import importlib
import os
import re
import signal
import sys
import threading
import warnings as python_warnings

from ..errors import (
    TERMINATION_SIGNALS,
    Interrupted,
    OutputError,
    ScenarioError,
    SweepError,
    SystemDescriptionError,
    Terminated,
    VariantError,
    signal_name,
)
from ..version import package_version
from .console import EXIT_BAD_INPUT, EXIT_INTERRUPTED, exit_status_of_signal, show_warning

# command name -> (its module in cosim.cli, with add_arguments and run; its line in `--help`), in
# the order `--help` lists them. Only the command given is imported: the modules import most of
# cosim between them, which `uuv-cosim --help` and every other command would pay at start.
COMMANDS = {
    "run": ("run", "run a scenario (built-in name or .toml file)"),
    "sweep": ("sweep", "run a sweep or Monte Carlo study (built-in name or .toml spec)"),
    "build": ("build", "build the FMUs and the .ssp"),
    "show": ("show", "a block's parameters, inputs and outputs, an FMU's, a scenario or a sweep"),
    "list": ("listing", "list built-in scenarios, sweeps, parameter sets and block variants"),
    "derive": ("derive", "check (or --write) the derived parameter values"),
    "paper": ("paper", "run every paper run and write report.md (--out DIR, --check, --use)"),
    "stability": ("stability", "eigenvalues of the vehicle variants in steady surge (--out DIR)"),
    "modelcard": ("modelcard", "write (or --check) docs/model.md"),
}
BAD_INPUT = (ScenarioError, SystemDescriptionError, VariantError, OutputError, SweepError)


def parser(argv=()):
    """The argparse tree: ``uuv-cosim COMMAND [options]``, with the options of the command
    that ``argv`` names (its first word that is not an option), if it names one."""
    top = argparse.ArgumentParser(prog="uuv-cosim",
                                  description="Gen2 four-fin UUV as FMI co-simulation FMUs, run from SSP.")
    top.add_argument("--version", action=_ShowVersion)
    commands = top.add_subparsers(dest="command", required=True)
    given = next((word for word in argv if not word.startswith("-")), None)
    for name, (module_name, help_line) in COMMANDS.items():
        command = commands.add_parser(name, help=help_line)
        if name == given:
            module = importlib.import_module(f"cosim.cli.{module_name}")
            command.description = module.__doc__.split("\n")[0]
            module.add_arguments(command)
            command.set_defaults(handler=module.run)
    return top


class _ShowVersion(argparse.Action):
    """``--version``: the package's version, looked up only when asked for (importlib.metadata
    takes a twentieth of a second, which every other command would pay at start)."""

    def __init__(self, option_strings, dest, **kwargs):
        super().__init__(option_strings, dest, nargs=0, help="show the version and exit")

    def __call__(self, parser, namespace, values, option_string=None):
        print(f"uuv-cosim {package_version()}")
        parser.exit()


def _terminate(signum, frame):
    raise Terminated(signum)


@contextlib.contextmanager
def terminate_as_interrupt():
    """SIGTERM and SIGHUP raise :class:`Terminated` while the command runs (handlers
    can only be set in the main thread: elsewhere they stay as they are)."""
    numbers = list(TERMINATION_SIGNALS)
    if threading.current_thread() is not threading.main_thread():
        numbers = []
    previous = {signum: signal.signal(signum, _terminate) for signum in numbers}
    try:
        yield
    finally:
        for signum, action in previous.items():
            signal.signal(signum, action)


def _quiet_stdout():
    """A reader that went away (``| head -1``): the rest of the output goes nowhere,
    and Python's flush at exit finds nothing to complain about."""
    with contextlib.suppress(OSError, ValueError):
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())


def main(argv=None):
    """The console script: exit 0 on success, 2 for bad input, 1 for a run that
    failed, 128 + the signal's number when stopped by one (Ctrl-C 130, SIGTERM 143,
    SIGHUP 129), 141 when the reader of the output went away; every error is one
    line on stderr."""
    python_warnings.showwarning = show_warning
    try:
        with terminate_as_interrupt():
            argv = sys.argv[1:] if argv is None else list(argv)
            args = parser(argv).parse_args(argv)
            status = args.handler(args)
            sys.stdout.flush()  # a closed pipe shows here, not at exit
            return status
    except BAD_INPUT as error:
        message = str(error)
        if isinstance(error, VariantError):  # the API's argument names are the CLI's flags here
            message = re.sub(r"^(use|fmi) ", r"--\1 ", message)
        print(f"error: {message}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Interrupted as error:
        print(str(error), file=sys.stderr)
        return exit_status_of_signal(error.signum)
    except Terminated as stop:
        print(f"stopped by {signal_name(stop.signum)}", file=sys.stderr)
        return exit_status_of_signal(stop.signum)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        _quiet_stdout()
        return exit_status_of_signal(signal.SIGPIPE)


if __name__ == "__main__":
    sys.exit(main())
