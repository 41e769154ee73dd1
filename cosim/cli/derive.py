"""``uuv-cosim derive``: check (or rewrite) the derived parameter values."""
import sys

from ..reports.derivation import derive_all, differences, write


def add_arguments(parser):
    parser.add_argument("--write", action="store_true", help="rewrite the parameter files")


def run(args):
    derived = derive_all()
    for set_name, blocks in derived.items():
        print(f"{set_name}: " + ", ".join(f"{k} = {v:.4g}" for k, v in blocks["calibration"].items()))
    if args.write:
        write(derived)
        print("parameter files rewritten")
        return 0
    found = differences(derived)
    for path, name, set_name, current, value in found:
        print(f"{path}: {name} [{set_name}] is {current}, derivation gives {value:.12g}")
    if not found:
        print("every derived value matches the parameter files")
    else:
        print(f"{len(found)} derived value(s) differ: `uuv-cosim derive --write` rewrites them", file=sys.stderr)
    return 1 if found else 0
