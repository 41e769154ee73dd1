"""Every data file the package reads at run time is installed with it: a non-Python file
under cosim/, fmus/ or ssp/ that pyproject.toml's package-data does not name would be
missing from a `pip install .` (the editable install of development would not show it)."""
import fnmatch
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("cosim", "fmus", "ssp")


def test_every_data_file_is_named_by_package_data():
    package_data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]
    missing = []
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*")):
            if not path.is_file() or path.suffix in (".py", ".pyc") or "__pycache__" in path.parts:
                continue
            relative = path.relative_to(ROOT)
            named = False
            for depth in range(1, len(relative.parts)):
                owner = ".".join(relative.parts[:depth])
                inside = "/".join(relative.parts[depth:])
                named = named or any(fnmatch.fnmatch(inside, glob) for glob in package_data.get(owner, ()))
            if not named:
                missing.append(str(relative))
    assert missing == [], f"not in pyproject.toml's [tool.setuptools.package-data]: {missing}"
