"""The package's layering, read from the source: which package may import which, no import
cycle, no import of our own code hidden inside a function, and a model package (fmus/) that
knows nothing of the co-simulation layer or of the repository it lives in.

Two documented exceptions, so that ``import cosim`` and ``uuv-cosim --help`` start fast:
``cosim/__init__.py`` imports the public API's functions on first use (PEP 562) from its table
``API_MODULES``, and ``cosim/cli/main.py`` imports only the command given from its table
``COMMANDS``; the tables are read here as those modules' imports, and nothing else in the
package may import our own code through importlib."""
import ast
from pathlib import Path

import pytest

import cosim

ROOT = Path(__file__).resolve().parents[1]
# lower layers first: a module may import its own layer and the layers before it
LAYERS = (
    ("cosim.errors", "cosim.files", "cosim.quantities", "cosim.progress", "cosim.readers", "cosim.version"),
    ("cosim.catalog", "cosim.fmu"),
    ("cosim.system",),
    ("cosim.master",),
    ("cosim.scenario",),
    ("cosim.runner",),
    ("cosim.study",),
    ("cosim.reports",),
    ("cosim.cli", "cosim"),
)


def _module_name(path):
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules(package):
    return {_module_name(path): path for path in sorted((ROOT / package).rglob("*.py"))}


def _imports(name, path):
    """[(imported module, line, inside a function)] of the project's own modules."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    in_function = {id(node) for function in ast.walk(tree)
                   if isinstance(function, (ast.FunctionDef, ast.AsyncFunctionDef))
                   for node in ast.walk(function)}
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            # a name imported from a module, or a module imported from a package: the longest
            # module prefix of target.name is the module depended on (see _own_module)
            targets = [f"{target}.{alias.name}" for alias in node.names]
        elif isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        else:
            continue
        for target in targets:
            if target.split(".")[0] in ("cosim", "fmus", "ssp"):
                found.append((target, node.lineno, id(node) in in_function))
    return found + _lazy_imports(name, tree)


def _lazy_imports(name, tree):
    """[(module, line, False)] of a table of imports made on first use: the package's
    ``API_MODULES`` (values: modules), the CLI's ``COMMANDS`` (values: (module in cosim.cli, help))."""
    table, module_of = {"cosim": ("API_MODULES", lambda value: value.value),
                        "cosim.cli.main": ("COMMANDS", lambda value: f"cosim.cli.{value.elts[0].value}")}.get(
        name, (None, None))
    if table is None:
        return []
    for node in tree.body:
        if isinstance(node, ast.Assign) and [getattr(t, "id", None) for t in node.targets] == [table]:
            return [(module_of(value), node.lineno, False) for value in node.value.values]
    return []


def _own_module(target, modules):
    """The module of ``modules`` that ``target`` names (a module, or a name in one), or None."""
    while target and target not in modules:
        target = target.rpartition(".")[0]
    return target or None


def _layer(module):
    for index, layer in enumerate(LAYERS):
        if any(module == prefix or module.startswith(prefix + ".") for prefix in layer if prefix != "cosim"):
            return index
    return len(LAYERS) - 1 if module == "cosim" else None


COSIM = _modules("cosim")
GRAPH = {name: {_own_module(target, COSIM) for target, _, _ in _imports(name, path)} - {None, name}
         for name, path in COSIM.items()}


def test_every_module_has_a_layer():
    assert [name for name in COSIM if _layer(name) is None] == []


@pytest.mark.parametrize("name", sorted(COSIM))
def test_a_module_imports_only_its_own_layer_and_the_ones_below(name):
    upward = sorted(target for target in GRAPH[name] if _layer(target) > _layer(name))
    assert upward == [], f"{name} (layer {_layer(name)}) imports from higher layers: {upward}"


def test_there_is_no_import_cycle():
    state, stack = {}, []

    def visit(node):
        state[node] = "open"
        stack.append(node)
        for target in sorted(GRAPH[node]):
            assert state.get(target) != "open", "import cycle: " + " -> ".join(stack[stack.index(target):] + [target])
            if target not in state:
                visit(target)
        stack.pop()
        state[node] = "done"

    for node in sorted(GRAPH):
        if node not in state:
            visit(node)


def test_no_import_of_our_own_code_inside_a_function():
    hidden = [f"{path.relative_to(ROOT)}:{line} imports {target}"
              for name, path in COSIM.items() for target, line, inside in _imports(name, path)
              if inside and target.startswith("cosim")]
    assert hidden == []


def _import_module_calls(path):
    """[(line, name of the function it is in)] of every importlib.import_module call in ``path``."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return [(call.lineno, function.name) for function in ast.walk(tree)
            if isinstance(function, (ast.FunctionDef, ast.AsyncFunctionDef)) for call in ast.walk(function)
            if isinstance(call, ast.Call) and getattr(call.func, "attr", None) == "import_module"]


def test_our_own_code_is_imported_through_importlib_only_by_the_public_api_table():
    found = {}
    for name, path in COSIM.items():
        text = path.read_text(encoding="utf-8")
        for line, function in _import_module_calls(path):
            argument = text.splitlines()[line - 1]
            if "cosim" in argument or "API_MODULES" in argument:
                found.setdefault(name, []).append(function)
    assert found == {"cosim": ["__getattr__"], "cosim.cli.main": ["parser"]}


def test_the_public_api_table_names_the_modules_that_define_its_names():
    eager = set(cosim.__all__) - set(cosim.API_MODULES)  # the errors, imported with the package
    assert set(cosim.API_MODULES) <= set(cosim.__all__) and eager <= set(vars(cosim))
    for public, module in cosim.API_MODULES.items():
        tree = ast.parse(COSIM[module].read_text(encoding="utf-8"))
        defined = {node.name for node in tree.body if isinstance(node, (ast.FunctionDef, ast.ClassDef))}
        assert public in defined, f"{module} defines no {public}"


def test_the_model_package_knows_nothing_of_cosim_or_the_repository():
    found = []
    for name, path in _modules("fmus").items():
        found += [f"{path.relative_to(ROOT)}:{line} imports {target}"
                  for target, line, _ in _imports(name, path) if target.startswith(("cosim", "ssp"))]
        text = path.read_text(encoding="utf-8")
        found += [f"{path.relative_to(ROOT)} mentions {word}" for word in ("pyproject", "SOURCE_TREE", ".git")
                  if word in text]
    assert found == []
