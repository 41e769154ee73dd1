"""The repository a developer runs from: where ``derive --write``, ``modelcard`` and the
README's figures write. An installed copy (site-packages) has none of these files."""
from pathlib import Path


def _is_checkout(folder):
    project = folder / "pyproject.toml"
    return project.is_file() and 'name = "uuv-cosim"' in project.read_text(encoding="utf-8")


# the source tree of a checkout or an editable install (None when installed)
SOURCE_TREE = Path(__file__).resolve().parents[2]
if not _is_checkout(SOURCE_TREE):
    SOURCE_TREE = None


def require_source_tree(what):
    """The repository root; SystemExit naming ``what`` when running from an installed copy."""
    if SOURCE_TREE is None:
        raise SystemExit(f"{what} edits the repository's files: run it from a source checkout "
                         "(pip install -e .), not from an installed copy")
    return SOURCE_TREE


def checkout_file(relative):
    """``relative`` (``docs/model.md``) in the source tree, else in the current folder when it
    is a clone of the project (``pip install .`` leaves an installed copy beside the clone),
    else None."""
    if SOURCE_TREE is not None:
        return SOURCE_TREE / relative
    if _is_checkout(Path.cwd()):
        return Path.cwd() / relative
    return None
