"""The CSV writer (cosim.runner.outputs.write_csv) writes the bytes the csv module writes,
value by value, for every value a double can hold, across its chunks and from a mapped file."""
import csv
import types

import numpy as np
import pytest

from cosim.runner import outputs

AWKWARD = [0.0, -0.0, 1.0, -1.5, 0.1, 1 / 3, 1e16, 1e-5, 1e-4, 123456789012345678.0, 5e-324,
           2.2250738585072014e-308, 1.7976931348623157e308, float("inf"), float("-inf"), float("nan"),
           45.0, 0.1803810940614452, 6.245004513516506e-17]


def result_of(array, units=None):
    return types.SimpleNamespace(results=array, units=units or {})


def structured(columns):
    """A recorder-like structured array: ``time`` and one float64 column per entry of ``columns``."""
    rows = len(next(iter(columns.values())))
    array = np.zeros(rows, dtype=[("time", float)] + [(name, float) for name in columns])
    array["time"] = np.arange(rows) * 0.01
    for name, values in columns.items():
        array[name] = values
    return array


def written_by_the_csv_module(result, path):
    with open(path, "w", newline="") as file:
        writer = csv.writer(file)
        writer.writerow([outputs._header(result, name) for name in result.results.dtype.names])
        writer.writerows(result.results.tolist())
    return path.read_bytes()


@pytest.mark.parametrize("rows", [1, 7, outputs.CSV_CHUNK_ROWS + 3])
def test_csv_is_byte_identical_to_the_csv_module(tmp_path, rows):
    rng = np.random.default_rng(rows)
    awkward = np.resize(np.array(AWKWARD), rows)
    result = result_of(structured({"a.x": awkward, "a.noise": rng.normal(size=rows),
                                   "b.constant": np.full(rows, 0.4), "b.steps": np.round(rng.normal(size=rows), 1)}),
                       units={"a.x": "m", "time": "s"})
    outputs.write_csv(result, tmp_path / "fast.csv")
    assert (tmp_path / "fast.csv").read_bytes() == written_by_the_csv_module(result, tmp_path / "module.csv")
    assert (tmp_path / "fast.csv").read_text().splitlines()[0] == "time [s],a.x [m],a.noise,b.constant,b.steps"


def test_csv_reads_back_the_same_doubles_and_keeps_the_sign_of_zero(tmp_path):
    result = result_of(structured({"a.x": np.array(AWKWARD)}))
    outputs.write_csv(result, tmp_path / "out.csv")
    lines = (tmp_path / "out.csv").read_text().splitlines()[1:]
    back = np.array([float(line.split(",")[1]) for line in lines])
    np.testing.assert_array_equal(back, result.results["a.x"])
    assert lines[1].split(",")[1] == "-0.0" and lines[0].split(",")[1] == "0.0"


def test_csv_of_a_mapped_result_and_of_no_rows(tmp_path):
    array = structured({"a.x": np.linspace(0, 1, 50)})
    array.tofile(tmp_path / "rows.bin")
    mapped = np.memmap(tmp_path / "rows.bin", dtype=array.dtype, mode="r", shape=(50,))
    outputs.write_csv(result_of(mapped), tmp_path / "mapped.csv")
    assert (tmp_path / "mapped.csv").read_bytes() == written_by_the_csv_module(result_of(array), tmp_path / "m.csv")
    outputs.write_csv(result_of(array[:0]), tmp_path / "empty.csv")
    assert (tmp_path / "empty.csv").read_bytes() == b"time,a.x\r\n"


def test_csv_of_columns_that_are_not_doubles_goes_value_by_value(tmp_path):
    array = np.zeros(3, dtype=[("time", float), ("a.count", np.int32)])
    array["a.count"] = [1, -2, 3]
    outputs.write_csv(result_of(array), tmp_path / "ints.csv")
    assert (tmp_path / "ints.csv").read_bytes() == written_by_the_csv_module(result_of(array), tmp_path / "m.csv")
