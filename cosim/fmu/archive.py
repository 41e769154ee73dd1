"""Reproducible zip archives, for FMUs and the .ssp alike."""
import zipfile

ZIP_DATE = (1980, 1, 1, 0, 0, 0)


def compression(name):
    """(zip method, level) of an entry: an FMU inside an .ssp is compressed already (stored);
    shared libraries and the runtime's zip deflate fast (level 1: 4x the speed of the
    default for 10 % more bytes, on the carried libpython); the rest at zlib's default."""
    if name.endswith(".fmu"):
        return zipfile.ZIP_STORED, None
    if name.endswith((".so", ".zip")) or ".so." in name:
        return zipfile.ZIP_DEFLATED, 1
    return zipfile.ZIP_DEFLATED, 6


def write_archive(path, entries):
    """A zip archive of ``{name: bytes}`` that depends only on them: sorted
    entries, a fixed timestamp and fixed permissions (FMUs and .ssp alike)."""
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        for name in sorted(entries):
            info = zipfile.ZipInfo(name, date_time=ZIP_DATE)
            info.compress_type, level = compression(name)
            info.external_attr = 0o644 << 16
            archive.writestr(info, entries[name], compresslevel=level)


def fmu_archive_problem(path):
    """Why ``path`` is not a readable FMU, or None."""
    from fmpy import read_model_description
    if not zipfile.is_zipfile(path):
        return f"{path} is not an FMU (not a zip archive)"
    try:
        with zipfile.ZipFile(path) as archive:
            if "modelDescription.xml" not in archive.namelist():
                return f"{path} is not an FMU (no modelDescription.xml in the archive)"
        read_model_description(str(path), validate=False)
    except Exception as error:  # fmpy raises bare exceptions for a broken model description
        return f"{path}: cannot read its modelDescription.xml: {error}"
    return None
