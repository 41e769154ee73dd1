"""``uuv-cosim modelcard``: write (or check) the model card, docs/model.md."""
import sys
from pathlib import Path

from ..reports.checkout import checkout_file
from ..reports.modelcard import render
from .console import EXIT_BAD_INPUT

CARD = "docs/model.md"


def add_arguments(parser):
    parser.add_argument("--check", action="store_true",
                        help="exit 1 if the card on disk differs from the rendered one")
    parser.add_argument("--output", type=Path, help=f"card path (default: {CARD} of the source checkout)")


def run(args):
    output = args.output or checkout_file(CARD)
    if output is None:
        print(f"uuv-cosim modelcard: no {CARD} to check or write here: run it in the repository's "
              "folder (a clone), or give --output PATH", file=sys.stderr)
        return EXIT_BAD_INPUT
    text = render()
    if args.check:
        current = output.read_text(encoding="utf-8") if output.exists() else None
        if current != text:
            print(f"{output} is out of date: run `uuv-cosim modelcard`", file=sys.stderr)
            return 1
        print(f"{output} is up to date")
        return 0
    output.parent.mkdir(parents=True, exist_ok=True)
    output.write_text(text, encoding="utf-8")
    print(f"wrote {output}")
    return 0
