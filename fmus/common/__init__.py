"""Support shared by every block: Fossen's matrix helpers, parameter files and
the pythonfmu slave base."""
