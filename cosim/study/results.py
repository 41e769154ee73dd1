"""A sweep's results: the :class:`SweepResult` and the files it leaves in its folder.

    sweep.csv        one row per run (written as each run finishes, so that an
                     interrupt loses none, then once more in run-id order)
    manifest.json    the spec, its SHA-256 (what --resume matches), the units of
                     the columns, the package version and the systems' checksums
    traces/          run_<id>.csv of the signals the spec keeps
    *.png            the plots (:mod:`cosim.study.plots`)
"""
import csv
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional

from ..errors import SweepError
from ..runner.outputs import now
from ..version import package_version
from .files import RowAppender, csv_text, write_text
from .plots import plot_sweep
from .spec import SweepSpec

FIXED_COLUMNS = ("run_id",)
TAIL_COLUMNS = ("status", "error", "notes", "wall_time_s")  # notes: why a metric of the row is NaN
CSV_NAME = "sweep.csv"
MANIFEST_NAME = "manifest.json"


@dataclass
class SweepResult:
    """One row per run (dicts keyed by :attr:`columns`), where they were written."""
    spec: SweepSpec
    columns: List[str]
    rows: List[dict]
    total: int
    out_dir: Optional[Path] = None
    files: Dict[str, Path] = field(default_factory=dict)

    def column(self, name):
        """A column as a numpy array (float where it can be)."""
        import numpy as np
        values = [row.get(name) for row in self.rows]
        try:
            return np.array([np.nan if v in (None, "") else float(v) for v in values])
        except (TypeError, ValueError):
            return np.array(values, dtype=object)

    @property
    def failed(self):
        return [row for row in self.rows if row["status"] != "ok"]


def sweep_columns(spec, metric_names):
    """sweep.csv's columns: the run id, the swept variables, use and seed when they
    vary, the metrics, then status, error and wall time."""
    extra = (["use"] if len(spec.use) > 1 or spec.use != [{}] else []) + (["seed"] if spec.seeds else [])
    return list(FIXED_COLUMNS) + spec.variables + extra + list(metric_names) + list(TAIL_COLUMNS)


def previous_rows(out_dir, spec, total, resume, overwrite):
    """The finished rows of an earlier sweep in out_dir that --resume continues
    ([] without one); an earlier sweep's files are refused unless resumed (same
    spec only, every run id one of its ``total`` runs, once) or overwritten."""
    csv_path, manifest = out_dir / CSV_NAME, out_dir / MANIFEST_NAME
    if not csv_path.exists():
        return []
    if resume:
        try:
            recorded = json.loads(manifest.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            raise SweepError(f"--resume: {manifest} is missing or unreadable, so {csv_path} cannot be "
                             "matched to this spec") from None
        if recorded.get("spec_sha256") != spec.digest:
            raise SweepError(f"--resume: {csv_path} comes from another spec (manifest {manifest}); "
                             "use another --out, or --overwrite to start afresh")
        numbered = [(line, row) for line, row in _read_rows(csv_path) if row.get("status") in ("ok", "failed")]
        return _checked_run_ids(csv_path, numbered, total)
    if not overwrite:
        raise SweepError(f"{csv_path} exists (an earlier sweep): use --resume to finish it, "
                         "--overwrite to replace it, or another --out")
    return []


def finish(result, writer, plots=False):
    """Sort the rows by run id and write sweep.csv once more in that order (it was
    appended to as the runs finished); the plots too when asked."""
    result.rows.sort(key=lambda row: int(row["run_id"]))
    if writer:
        writer.close()
        _write_rows(writer.path, result.columns, result.rows)
        result.files["csv"] = writer.path
        result.files["manifest"] = result.out_dir / MANIFEST_NAME
        if plots and result.rows:
            result.files.update(plot_sweep(result, result.out_dir))
    return result


class RowWriter:
    """Appends each finished row to sweep.csv at once (whole rows only, see
    :class:`~cosim.study.files.RowAppender`), so an interrupt or a kill loses none."""

    def __init__(self, path, columns, append):
        self.path = path
        self.columns = columns
        self.file = RowAppender(path, header=None if append else csv_text(columns, []))

    def write(self, row):
        self.file.append(csv_text(None, [_line(self.columns, row)]))

    def close(self):
        self.file.close()


def _cell(value):
    if isinstance(value, float):
        return repr(value)
    return value


def _line(columns, row):
    return [_cell(row.get(name, "")) for name in columns]


def _write_rows(path, columns, rows):
    write_text(path, csv_text(columns, [_line(columns, row) for row in rows]))


def _read_rows(path):
    """[(line number, row)] of a sweep.csv, each row checked whole."""
    with open(path, newline="", encoding="utf-8", errors="replace") as file:
        reader = csv.DictReader(file)
        found = []
        for row in reader:
            if None in row or None in row.values():
                raise SweepError(f"--resume: {path} line {reader.line_num}: not a whole row of "
                                 f"{len(reader.fieldnames)} columns (a torn file): remove the line, or --overwrite")
            found.append((reader.line_num, row))
        return found


def _checked_run_ids(path, numbered_rows, total):
    """The rows of an earlier sweep whose run ids are runs of this spec, each once;
    anything else refused naming the line."""
    seen = {}
    for line, row in numbered_rows:
        text = row.get("run_id", "")
        run_id = int(text) if text.strip().isdigit() else None
        if run_id is None or run_id >= total:
            raise SweepError(f"--resume: {path} line {line}: run_id {text!r} is not a run of this spec "
                             f"(0 to {total - 1}): remove the line, or --overwrite")
        if run_id in seen:
            raise SweepError(f"--resume: {path} lines {seen[run_id]} and {line}: run_id {run_id} twice: "
                             "remove one, or --overwrite")
        seen[run_id] = line
    return [row for _, row in numbered_rows]


def write_trace(out_dir, run_id, trace):
    """traces/run_<id>.csv: the run's kept signals ({name: array}), one column each."""
    folder = out_dir / "traces"
    folder.mkdir(exist_ok=True)
    names = list(trace)
    write_text(folder / f"run_{run_id:04d}.csv", csv_text(names, zip(*(trace[n].tolist() for n in names))))


def _fmu_checksums(system):
    """{an FMU's path in the loaded .ssp: its SHA-256}, as unpacking it recorded them."""
    return dict(sorted(system.unpacked.fmu_digests.items()))


def write_manifest(out_dir, spec, builds, systems, digests, total, units):
    """manifest.json: the spec, the runs' count, the columns' units and the systems
    ({use key: :class:`cosim.system.cache.Build`}, and each loaded in ``systems``: their
    digests and their FMUs', and whether the build cache gave them) of a sweep."""
    manifest = {
        "spec_file": str(spec.path) if spec.path else None,
        "spec": spec.text,
        "spec_sha256": spec.digest,
        "runs": total,
        "units": units,   # sweep.csv column -> unit: swept values in the variables' declared units
        "package_version": package_version(),
        "started": now(),
        "systems": [{"use": dict(key), "ssp_sha256_16": digests[key][:16], "fmus": _fmu_checksums(systems[key]),
                     "build": build.provenance()} for key, build in builds.items()],
    }
    write_text(out_dir / MANIFEST_NAME, json.dumps(manifest, indent=2) + "\n")
