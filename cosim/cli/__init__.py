"""The ``uuv-cosim`` command line: one argparse tree (:mod:`cosim.cli.main`), one
module per command, each with ``HELP``, ``add_arguments(parser)`` and ``run(args)``."""
