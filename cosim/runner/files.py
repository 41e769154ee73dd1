"""Writing files so that a failure never leaves a torn file under a result's name:
each file is written beside its destination under a hidden name and renamed into
place once complete (a rename within one folder is atomic on POSIX), and a
destination that is a symbolic link is refused, never written through.
"""
import contextlib
import os
import shutil
import tempfile
from pathlib import Path

from ..errors import OutputError

PARTIAL = ".partial"  # part of the hidden name a file has while it is written


def refuse_link(path, name="--out"):
    """OutputError if ``path`` is a symbolic link (dangling or not): writing there
    would change a file elsewhere, or create one outside the output folder."""
    path = Path(path)
    if path.is_symlink():
        raise OutputError(f"{name} {path.parent}: {path.name} is a symbolic link (to {os.readlink(path)}); "
                          "refusing to write through it: remove it or choose another folder")


def hidden_twin(path):
    """A new, empty file beside ``path`` with a hidden name and ``path``'s suffix
    (numpy and scipy add a suffix a name lacks)."""
    path = Path(path)
    handle, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=PARTIAL + path.suffix)
    os.close(handle)
    return Path(name)


class WriteFailed(OSError):
    """Writing ``path`` failed (``reason``); nothing was left under its name."""

    def __init__(self, path, reason):
        super().__init__(f"could not write {path} ({reason})")
        self.path, self.reason = Path(path), reason


@contextlib.contextmanager
def files_in_place(paths):
    """Yield {key: hidden path} for {key: destination}; when the block ends without
    an error, rename every hidden file onto its destination (the destinations'
    earlier files stay whole until then); after an error (or a signal) remove them
    all and leave the destinations as they were. A writing error is re-raised as
    :class:`WriteFailed` naming the destination."""
    for path in paths.values():
        refuse_link(path)
    hidden = {}
    current = None
    try:
        for key, path in paths.items():
            current = path
            hidden[key] = hidden_twin(path)
        current = None
        yield hidden, _Tracker(hidden, paths)
        for key, path in paths.items():
            if hidden[key].exists():
                refuse_link(path)
                os.replace(hidden[key], path)
    except OSError as error:
        if isinstance(error, WriteFailed):
            raise
        raise WriteFailed(current or error.filename or "a file", error.strerror or str(error)) from None
    finally:
        for path in hidden.values():
            with contextlib.suppress(FileNotFoundError):
                path.unlink()


class _Tracker:
    """Which destination a block is writing, so that an error names it."""

    def __init__(self, hidden, paths):
        self._hidden, self._paths = hidden, paths

    @contextlib.contextmanager
    def writing(self, key):
        try:
            yield self._hidden[key]
        except OSError as error:
            raise WriteFailed(self._paths[key], error.strerror or str(error)) from None


def replace_file(source, destination):
    """Copy ``source`` beside ``destination`` and rename it into place (a link refused)."""
    destination = Path(destination)
    with files_in_place({"file": destination}) as (hidden, _):
        shutil.copyfile(source, hidden["file"])
