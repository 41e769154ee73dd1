"""Installed versions, of this package and of those it builds with, read only when asked for
(importlib.metadata takes a twentieth of a second to import)."""


def installed_version(distribution, missing=None):
    """The installed version of ``distribution`` (a pip name), ``missing`` if it is not installed."""
    from importlib import metadata

    try:
        return metadata.version(distribution)
    except metadata.PackageNotFoundError:
        return missing


def package_version():
    """uuv-cosim's version, "unknown" when it runs from sources that were never installed."""
    return installed_version("uuv-cosim", "unknown")
