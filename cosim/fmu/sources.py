"""What an FMU carries: the files of the model package (:mod:`fmus`) that its slave runs.

An FMU bundles only its slave module, its FMI version's exporter, the modules of the
package these import (transitively) and the data files those modules read, with the
``__init__.py`` of every package on the way: not the other variants of its block, not
the other exporter, not the readme. Both are found in the sources themselves:

* the model package imports its own modules relatively (``from ..common.slave import
  BlockSlave``), the only way that works under the FMU's own package name; an absolute
  ``import fmus...`` is refused here, since it could not run inside an FMU;
* a module names the data files it reads beside it as ``Path(__file__).with_name("...")``.
"""
import ast
from pathlib import Path, PurePosixPath

import fmus

SOURCE_ROOT = Path(fmus.__file__).resolve().parent
EXPORT_MODULES = {2: "common/fmi2_export.py", 3: "common/fmi3_export.py"}


def bundled_files(recipe, fmi):
    """The files an FMU of ``recipe`` in FMI version ``fmi`` runs, as sorted POSIX paths
    relative to :data:`SOURCE_ROOT` (``vehicle/slave.py``, ``vehicle/parameters.json``, ...)."""
    pending = [PurePosixPath(recipe.block, f"{recipe.slave_module}.py"), PurePosixPath(EXPORT_MODULES[fmi])]
    found = set()
    while pending:
        path = pending.pop()
        if path in found:
            continue
        found.add(path)
        if path.suffix == ".py":
            pending += _needed_by(path)
    packages = {parent / "__init__.py" for path in found for parent in path.parents}
    return sorted(str(path) for path in found | {init for init in packages if _exists(init)})


def _exists(path):
    return (SOURCE_ROOT / path).is_file()


def _needed_by(module_path):
    """The package's modules ``module_path`` imports and the data files it names."""
    tree = ast.parse((SOURCE_ROOT / module_path).read_text(encoding="utf-8"), str(module_path))
    needed = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import) and any(a.name.partition(".")[0] == "fmus" for a in node.names):
            raise ValueError(f"fmus/{module_path}: line {node.lineno}: imports fmus absolutely; "
                             "the model package imports its own modules relatively")
        if isinstance(node, ast.ImportFrom) and (node.level or (node.module or "").partition(".")[0] == "fmus"):
            if not node.level:
                raise ValueError(f"fmus/{module_path}: line {node.lineno}: imports from fmus absolutely; "
                                 "the model package imports its own modules relatively")
            needed += _imported_modules(module_path, node)
        if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "with_name"
                and node.args and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)):
            needed.append(module_path.with_name(node.args[0].value))
    return needed


def _imported_modules(module_path, node):
    """The module files of a relative ``from ... import ...``: the module itself (or its
    package's ``__init__.py``), and any imported name that is a submodule."""
    package = module_path.parent
    for _ in range(node.level - 1):
        package = package.parent
    target = package.joinpath(*node.module.split(".")) if node.module else package
    candidates = [target.with_suffix(".py"), target / "__init__.py"] if node.module else []
    candidates += [target / f"{alias.name}.py" for alias in node.names]
    return [path for path in candidates if _exists(path)]
