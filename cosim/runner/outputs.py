"""What a run leaves behind: the recorded signals (CSV, MAT or NPZ), a plot, a
summary and a JSON manifest that says exactly what was run.

Files are named after the scenario and the variants (``dive.csv``,
``dive_fins-flapping.csv``) and never replace an earlier run's unless asked
(``dive_2.csv``, ...). The output folder is checked before a run starts. Every
file is written beside its destination under a hidden name and renamed into place
when all are complete (:mod:`cosim.files`): a failed write leaves no torn
file and an earlier result whole. If writing fails, the results go to a temporary
folder, ``write_error`` says which file failed and why, and a warning where they are.
"""
import csv
import json
import math
import operator
import os
import re
import tempfile
from datetime import datetime, timezone
from pathlib import Path

from ..errors import OutputError
from ..files import WriteFailed, files_in_place
from ..scenario import metrics
from ..version import package_version
from .plots import start_plot

FORMATS = ("csv", "mat", "npz")  # the first is the default, whose companions carry no format
CSV_CHUNK_ROWS = 10_000  # rows converted to text at a time: the memory a CSV write takes


def check_output_folder(out_dir, name="out_dir"):
    """Refuse, before anything runs, an output folder that is a file or cannot be
    created or written; ``name`` is what the caller calls it (``--out`` on the CLI)."""
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise OutputError(f"{name} {out_dir}: is a file, not a folder")
    existing = out_dir
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise OutputError(f"{name} {out_dir}: {existing} is a file, so the folder cannot be created")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise OutputError(f"{name} {out_dir}: cannot write into {existing} (permission denied)")
    # what the permissions do not tell (a read-only or virtual file system such as /proc):
    # make a nameless file in the innermost folder there is. The missing folders are not
    # made here: a check that made and removed them would race another run into the same
    # folder (one's mkdir or rmdir failing on the other's folder or files).
    try:
        with tempfile.TemporaryFile(dir=existing):
            pass
    except OSError as error:
        raise OutputError(f"{name} {out_dir}: cannot write there ({error.strerror or error})") from None


def check_format(data_format, name="data_format"):
    if data_format not in FORMATS:
        raise OutputError(f"{name} {data_format!r}: one of {', '.join(FORMATS)}")


def run_stem(result):
    """``dive``, or ``dive_fins-flapping_sensors-realistic`` for non-default variants."""
    tags = [f"{block}-{re.sub(r'[^A-Za-z0-9_.-]+', '_', name)}" for block, name in result.chosen_variants.items()]
    fmi3 = result.fmi3_components
    if fmi3:  # FMI 3.0 runs are named apart from FMI 2.0 ones: dive_fmi3, dive_fmi3-fins
        tags.append("fmi3" if len(fmi3) == len(result.fmus) else "fmi3-" + "-".join(fmi3))
    return "_".join([result.scenario.name] + tags)


def _paths(out_dir, stem, data_format):
    """``dive.csv`` with ``dive.png``, ``dive_summary.txt``, ``dive_manifest.json``; a
    format other than CSV names its companions too (``dive.mat`` with ``dive_mat.png``,
    ...), so each format keeps its own files and numbers them on its own."""
    companion = stem if data_format == FORMATS[0] else f"{stem}_{data_format}"
    return {"data": out_dir / f"{stem}.{data_format}", "png": out_dir / f"{companion}.png",
            "summary": out_dir / f"{companion}_summary.txt",
            "manifest": out_dir / f"{companion}_manifest.json"}


def refuse_links(out_dir, stem, data_format, name="out_dir"):
    """Before a run with ``overwrite``: OutputError if a file it would replace is a
    symbolic link (the run would replace the link, and a user meant the file)."""
    for path in _paths(Path(out_dir), stem, data_format).values():
        if path.is_symlink():
            raise OutputError(f"{name} {out_dir}: {path.name} is a symbolic link (to {os.readlink(path)}); "
                              "refusing to replace it: remove it or choose another folder")


def output_paths(out_dir, stem, data_format="csv", overwrite=False):
    """{kind: path}: ``stem.*``, or ``stem_2.*``, ... when an earlier run in the same
    format left files of those names (a CSV run's files do not number a MAT run's)."""
    candidate, n = _paths(out_dir, stem, data_format), 1
    # lexists: a dangling symbolic link takes its name too
    while not overwrite and any(os.path.lexists(path) for path in candidate.values()):
        n += 1
        candidate = _paths(out_dir, f"{stem}_{n}", data_format)
    return candidate


def write_outputs(result, out_dir, overwrite=False, data_format="csv", panels=None):
    """The data file, a PNG, the summary and the manifest; {kind: path}.

    Should ``out_dir`` fail to take them (a full disk, a folder removed during the
    run), none is left there half-written; they go to a new temporary folder instead,
    ``result.write_error`` says which file failed and why, and a warning where they
    are: the results of a run are never lost to a write error."""
    out_dir = Path(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        return _write_files(result, output_paths(out_dir, run_stem(result), data_format, overwrite), panels)
    except (OSError, OutputError) as error:  # OutputError: a destination became a symbolic link
        reason = f"could not write into {out_dir} ({error.strerror or error})" \
            if isinstance(error, OSError) and not isinstance(error, WriteFailed) else str(error)
        fallback = Path(tempfile.mkdtemp(prefix="uuv_cosim_results_"))
        result.write_error = reason
        result.warnings.append(f"{reason}; the results are in {fallback}")
        return _write_files(result, output_paths(fallback, run_stem(result), data_format, True), panels)


def _write_files(result, paths, panels):
    """Every file under a hidden name first, then all renamed into place."""
    kind = paths["data"].suffix[1:]
    if len(result.results) <= 1:
        paths.pop("png")
    files = {kind: paths["data"], **{k: paths[k] for k in ("png", "summary", "manifest") if k in paths}}
    with files_in_place(paths) as (hidden, tracker):
        # the figure is drawn (by the run's figure process, if it has one) while the data is written
        drawing = start_plot(result, hidden["png"], panels) if "png" in paths else None
        try:
            with tracker.writing("data") as data:
                {"csv": write_csv, "mat": write_mat, "npz": write_npz}[kind](result, data)
            if drawing is not None:
                with tracker.writing("png"):
                    drawing.finish()
        finally:
            if drawing is not None:
                drawing.cancel()  # before files_in_place removes what an error leaves
        with tracker.writing("summary") as text:
            text.write_text(summary(result) + "\n", encoding="utf-8")
        with tracker.writing("manifest") as text:
            text.write_text(json.dumps(manifest(result, files), indent=2) + "\n", encoding="utf-8")
    return files


def _header(result, name):
    unit = result.units.get(name)
    return f"{name} [{unit}]" if unit else name


def write_csv(result, path):
    """One column per signal, its unit in the header (``vehicle.depth [m]``); every value as
    Python writes a float (``repr``: the shortest text that reads back as the same double)."""
    data = result.results
    with open(path, "w", newline="") as file:
        writer = csv.writer(file)
        writer.writerow([_header(result, name) for name in data.dtype.names])
        doubles = _as_doubles(data)
        for start in range(0, len(data), CSV_CHUNK_ROWS):  # a long run is not copied whole
            if doubles is None:
                writer.writerows(data[start:start + CSV_CHUNK_ROWS].tolist())
            else:
                file.write(_csv_rows(doubles[start:start + CSV_CHUNK_ROWS]))


def _as_doubles(data):
    """The structured ``data`` seen as a 2-D float64 array (no copy), or None if a column is
    not a float64 (then the rows go through the csv module, value by value)."""
    import numpy as np

    names = data.dtype.names
    if data.dtype.itemsize != 8 * len(names) or any(data.dtype[n] != np.float64 for n in names):
        return None
    return np.asarray(data).view(np.float64).reshape(len(data), len(names))


def _csv_rows(block):
    """The CSV text of a 2-D float64 ``block``, as the csv module writes it (``repr`` of each
    value, comma-separated, CRLF-terminated), with each distinct value converted once: a
    run's constants and repeated values (most of a recording) cost one ``repr`` each."""
    import numpy as np

    if not block.size:
        return ""
    # distinct bit patterns, so that -0.0 keeps its sign (np.unique on floats merges it with 0.0)
    bits, which = np.unique(block.view(np.int64), return_inverse=True)
    texts = list(map(repr, bits.view(np.float64).tolist()))
    fields = operator.itemgetter(*which.ravel().tolist())(texts) if which.size > 1 else (texts[0],)
    rows = zip(*[iter(fields)] * block.shape[1])  # the flat fields, a row at a time
    return "\r\n".join(map(",".join, rows)) + "\r\n"

def _matlab_name(name):
    return re.sub(r"\W", "_", name)


def write_mat(result, path):
    """A MATLAB file (scipy.io): one vector per signal (``vehicle_depth``), and
    ``units`` and ``names`` structs mapping those names to units and to the signals."""
    import numpy as np
    from scipy.io import savemat
    data = {_matlab_name(n): np.asarray(result.results[n]) for n in result.results.dtype.names}
    data["units"] = {_matlab_name(n): result.units.get(n, "") for n in result.results.dtype.names}
    data["names"] = {_matlab_name(n): n for n in result.results.dtype.names}
    savemat(path, data, oned_as="column")


def write_npz(result, path):
    """numpy's .npz: one array per signal under its own name, and ``units`` (JSON text)."""
    import numpy as np
    arrays = {n: np.asarray(result.results[n]) for n in result.results.dtype.names}
    np.savez(path, **arrays, units=np.array(json.dumps({n: result.units.get(n, "") for n in arrays})))


def _format_value(value, unit):
    text = f"{value:g}" if isinstance(value, float) else repr(value) if isinstance(value, str) else str(value)
    return f"{text} {unit}" if unit and unit != "1" and not isinstance(value, (str, bool)) else text


def summary(result, with_error=True, with_warnings=True):
    """The run in a few lines: settings, variants, overrides with units, warnings,
    metrics with the reason of every NaN (and the error that stopped it, unless
    ``with_error`` is False, and the warnings unless ``with_warnings`` is False: the
    CLI prints those on stderr)."""
    scenario = result.scenario
    lines = [f"scenario {scenario.name}: {scenario.description}",
             f"  parameter set {scenario.parameter_set}, {scenario.algorithm}, "
             f"step {scenario.step_size:g} s, stop {scenario.stop_time:g} s, "
             f"{len(result.results)} rows recorded",
             f"  variants: {result.variants_label}; {result.fmi_label}"]
    for key, applied in result.overrides.items():
        lines.append(f"  set {key} = {_format_value(applied['value'], applied['unit'])} ({applied['source']})")
    if result.error and with_error:
        lines.append(f"  STOPPED EARLY: {result.error}")
    if with_warnings:
        lines += [f"  warning: {w}" for w in result.warnings]
    for metric in scenario.metrics:
        value = result.metrics.get(metric["name"], float("nan"))
        line = f"  {metric['name']}: {metrics.display(metric, value)}"
        if metric["name"] in result.metric_notes:
            line += f" ({result.metric_notes[metric['name']]})"
        lines.append(line)
    return "\n".join(lines)


def manifest(result, files=None):
    """Everything that says what this run was, as a JSON-ready dict."""
    scenario = result.scenario
    return {
        "scenario": scenario.name,
        "scenario_file": str(scenario.path) if scenario.path else None,
        "description": scenario.description,
        "parameter_set": scenario.parameter_set,
        "variants": result.variants,
        "fmi_versions": {component: fmu.get("fmi_version") for component, fmu in result.fmus.items()},
        "overrides": result.overrides,
        "stop_time_s": scenario.stop_time,
        "step_size_s": scenario.step_size,
        "algorithm": scenario.algorithm,
        "package_version": package_version(),
        "fmus": result.fmus,
        "build": result.build,
        "started": result.started,
        "wall_time_s": result.wall_time_s,
        "rows": int(len(result.results)),
        "error": result.error,
        "warnings": result.warnings,
        "metrics": {name: (None if not math.isfinite(v) else v) for name, v in result.metrics.items()},
        "metric_notes": result.metric_notes,
        "files": {kind: Path(path).name for kind, path in (files or {}).items()},
    }


def now():
    return datetime.now(timezone.utc).isoformat(timespec="seconds")
