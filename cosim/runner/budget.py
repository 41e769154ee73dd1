"""What a run will record, before it runs: the output interval as a number of steps
(one rule for ``--output-interval`` in seconds and the scenario's ``[record]
interval`` in steps), and the disk space the rows will take, refused above what
is free."""
import math
import os
import shutil
import tempfile
from pathlib import Path

from ..errors import OutputError, ScenarioError

# bytes a recorded value takes: CSV text (up to 17 significant digits, sign, exponent and
# a comma), the binary formats (float64), and the recorder's own file of rows (float64)
BYTES_PER_VALUE = {"csv": 24, "mat": 8, "npz": 8}
ROW_FILE_BYTES_PER_VALUE = 8
SPARE_BYTES = 16 * 2**20  # the PNG, summary and manifest, and room for the rest of the system


def record_interval_steps(output_interval, step_size, name="output_interval"):
    """Seconds between recorded rows -> a whole number (>= 1) of communication steps."""
    if isinstance(output_interval, bool) or not isinstance(output_interval, (int, float)) \
            or not math.isfinite(output_interval) or output_interval <= 0:
        raise ScenarioError(f"{name} {output_interval!r}: must be a finite number of seconds > 0")
    steps = output_interval / step_size
    if round(steps) < 1 or abs(steps - round(steps)) > 1e-9 * max(1.0, steps):
        raise ScenarioError(f"{name} {output_interval:g} s is not a whole number (>= 1) of communication "
                            f"steps of {step_size:g} s")
    return int(round(steps))


def recorded_rows(scenario):
    """Rows a run of ``scenario`` records: the start and every interval-th step."""
    steps = int(round(scenario.stop_time / scenario.step_size))
    return steps // scenario.record_interval + 1


def _device(folder):
    folder = Path(folder)
    while not folder.exists():
        folder = folder.parent
    return folder, os.stat(folder).st_dev


def check_disk_space(scenario, columns, out_dir, data_format, names):
    """OutputError if the rows to record (``columns`` values each, the time included)
    would not fit in the free space of ``out_dir`` (the data file) and of the
    temporary folder (the recorder's rows), naming the flags that record fewer."""
    rows = recorded_rows(scenario)
    needs = {}  # device -> (folder, bytes)
    places = [(tempfile.gettempdir(), ROW_FILE_BYTES_PER_VALUE)]
    if out_dir is not None:
        places.append((out_dir, BYTES_PER_VALUE.get(data_format, 24)))
    for folder, per_value in places:
        existing, device = _device(folder)
        _, before = needs.get(device, (existing, 0))
        needs[device] = (existing, before + rows * columns * per_value + SPARE_BYTES)
    for folder, need in needs.values():
        free = shutil.disk_usage(folder).free
        if need > free:
            raise OutputError(
                f"{names['stop_time']} {scenario.stop_time:g} s at {names['step_size']} {scenario.step_size:g} s "
                f"records {rows:,} rows of {columns} values: about {_size(need)}, more than the {_size(free)} "
                f"free in {folder}; record fewer rows with {names['output_interval']} (seconds between rows) "
                f"or a shorter {names['stop_time']}")
    return rows


def _size(count):
    for unit in ("B", "KiB", "MiB", "GiB"):
        if count < 1024 or unit == "GiB":
            return f"{count:.1f} {unit}" if unit != "B" else f"{count} B"
        count /= 1024
