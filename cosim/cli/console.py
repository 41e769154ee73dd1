"""What every command prints the same way: exit statuses, warnings, a run's summary and files."""
import sys

EXIT_OK, EXIT_RUN_FAILED, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130


def exit_status_of_signal(signum):
    """128 + the signal's number, as a shell reports a process a signal ended
    (SIGINT 130, SIGTERM 143, SIGHUP 129, SIGPIPE 141)."""
    return 128 + int(signum)

FMI_HELP = ("FMI version of the FMUs built: 2 (default) or 3 for all blocks, or BLOCK=VERSION "
            "for one (repeatable, e.g. --fmi 3 --fmi sensors=2)")
USE_HELP = "block variant or path to your own .fmu, e.g. fins=flapping (repeatable)"
REBUILD_HELP = ("build the FMUs and the .ssp afresh, replacing the build cache's entry (default: reuse it "
                "when nothing that goes into the build changed)")

shown_warnings = []


def show_warning(message, category, filename, lineno, file=None, line=None):
    """warnings.showwarning for the console: one line on stderr, remembered so that a
    run's summary does not print it a second time."""
    shown_warnings.append(str(message))
    print(f"warning: {message}", file=sys.stderr)
