"""Each data format numbers its own files: a CSV run's files never push a MAT or NPZ run to ``dive_3``."""
import json

import cosim
from cosim.runner.outputs import FORMATS, output_paths


def _leave(paths):
    for path in paths.values():
        path.write_text("an earlier run\n")


def test_each_format_numbers_its_own_files(tmp_path):
    _leave(output_paths(tmp_path, "dive", "csv"))
    _leave(output_paths(tmp_path, "dive", "csv"))  # dive.* and dive_2.* of two CSV runs
    mat = output_paths(tmp_path, "dive", "mat")
    assert mat["data"].name == "dive.mat"
    assert {path.name for path in mat.values()} == {"dive.mat", "dive_mat.png", "dive_mat_summary.txt",
                                                     "dive_mat_manifest.json"}
    assert not any(path.exists() for path in mat.values())  # nothing of the CSV runs is replaced
    _leave(mat)
    assert output_paths(tmp_path, "dive", "mat")["data"].name == "dive_2.mat"
    assert output_paths(tmp_path, "dive", "npz")["data"].name == "dive.npz"
    assert output_paths(tmp_path, "dive", "csv")["data"].name == "dive_3.csv"


def test_formats_never_share_a_file_name(tmp_path):
    names = [path.name for data_format in FORMATS for path in output_paths(tmp_path, "dive", data_format).values()]
    assert len(names) == len(set(names))


def test_a_mat_run_after_csv_runs_is_dive_mat(built_ssp, tmp_path):
    for _ in range(2):
        cosim.run("dive", ssp=built_ssp, stop_time=0.2, out_dir=tmp_path)
    result = cosim.run("dive", ssp=built_ssp, stop_time=0.2, out_dir=tmp_path, data_format="mat")
    assert result.files["mat"] == tmp_path / "dive.mat"
    manifest = json.loads(result.files["manifest"].read_text())
    assert manifest["files"]["mat"] == "dive.mat" and manifest["files"]["summary"] == "dive_mat_summary.txt"
    assert (tmp_path / "dive_2.csv").exists() and (tmp_path / "dive_manifest.json").exists()
