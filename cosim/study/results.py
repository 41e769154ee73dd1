"""A sweep's results: the :class:`SweepResult` and the files it leaves in its folder.

    sweep.csv        one row per run (written as each run finishes, so that an
                     interrupt loses none, then once more in run-id order)
    manifest.json    the spec, its SHA-256 (what --resume matches), the units of
                     the columns, the package version and the systems' checksums
    traces/          run_<id>.csv of the signals the spec keeps
    *.png            the plots (:mod:`cosim.study.plots`)
"""
import csv
import hashlib
import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional

import numpy as np

from ..errors import SweepError
from ..runner.outputs import now, package_version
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


def previous_rows(out_dir, spec, resume, overwrite):
    """The finished rows of an earlier sweep in out_dir that --resume continues
    ([] without one); an earlier sweep's files are refused unless resumed (same
    spec only) or overwritten."""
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
        return [row for row in _read_rows(csv_path) if row.get("status") in ("ok", "failed")]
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
    """Appends each finished row to sweep.csv at once, so an interrupt loses none."""

    def __init__(self, path, columns, append):
        self.path = path
        self.columns = columns
        self.file = open(path, "a" if append else "w", newline="", encoding="utf-8")
        self.writer = csv.DictWriter(self.file, fieldnames=columns, extrasaction="ignore")
        if not append:
            self.writer.writeheader()
            self.file.flush()

    def write(self, row):
        self.writer.writerow({k: _cell(v) for k, v in row.items()})
        self.file.flush()

    def close(self):
        if not self.file.closed:
            self.file.close()


def _cell(value):
    if isinstance(value, float):
        return repr(value)
    return value


def _write_rows(path, columns, rows):
    with open(path, "w", newline="", encoding="utf-8") as file:
        writer = csv.DictWriter(file, fieldnames=columns, extrasaction="ignore")
        writer.writeheader()
        writer.writerows({k: _cell(v) for k, v in row.items()} for row in rows)


def _read_rows(path):
    with open(path, newline="", encoding="utf-8") as file:
        return list(csv.DictReader(file))


def write_trace(out_dir, run_id, trace):
    """traces/run_<id>.csv: the run's kept signals ({name: array}), one column each."""
    folder = out_dir / "traces"
    folder.mkdir(exist_ok=True)
    names = list(trace)
    with open(folder / f"run_{run_id:04d}.csv", "w", newline="", encoding="utf-8") as file:
        writer = csv.writer(file)
        writer.writerow(names)
        writer.writerows(zip(*(trace[n].tolist() for n in names)))


def ssp_digest(path):
    """The first 16 hex digits of a .ssp's SHA-256: which built system a task runs."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]


def _fmu_checksums(ssp):
    with zipfile.ZipFile(ssp) as archive:
        return {name: hashlib.sha256(archive.read(name)).hexdigest()
                for name in sorted(archive.namelist()) if name.endswith(".fmu")}


def write_manifest(out_dir, spec, ssps, digests, total, units):
    """manifest.json: the spec, the runs' count, the columns' units and the systems
    ({use key: .ssp path}, with their digests) of a sweep."""
    manifest = {
        "spec_file": str(spec.path) if spec.path else None,
        "spec": spec.text,
        "spec_sha256": spec.digest,
        "runs": total,
        "units": units,   # sweep.csv column -> unit: swept values in the variables' declared units
        "package_version": package_version(),
        "started": now(),
        "systems": [{"use": dict(key), "ssp_sha256_16": digests[key], "fmus": _fmu_checksums(path)}
                    for key, path in ssps.items()],
    }
    (out_dir / MANIFEST_NAME).write_text(json.dumps(manifest, indent=2) + "\n", encoding="utf-8")
