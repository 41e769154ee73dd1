"""A scenario: :mod:`.definition` (the TOML file, parsed and checked on its own) and
:mod:`.metrics` (the metric functions and the one table of their kinds)."""
