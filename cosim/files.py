"""Writing files so that a failure never leaves a torn file under a result's name:
each file is written beside its destination under a hidden name and renamed into
place once complete (a rename within one folder is atomic on POSIX), and a
destination that is a symbolic link is refused, never written through. And where
the user's cache lives (:func:`cache_folder`), and a file's digest.
"""
import contextlib
import hashlib
import os
import shutil
import tempfile
import time
from pathlib import Path

from .errors import OutputError

PARTIAL = ".partial"  # part of the hidden name a file has while it is written
CACHE_VARIABLE = "UUV_COSIM_CACHE"
SETTLED_NS = 2 * 10**9  # a file modified longer ago than this is trusted by its stat (FileMemo)
ABANDONED_AFTER_S = 3600  # a hidden folder of the cache this old is a killed process's, not one being written


def cache_folder():
    """The folder of the user's cache (the build cache, the unpacked archives, the step
    kernel): ``$UUV_COSIM_CACHE``, ``$XDG_CACHE_HOME/uuv-cosim`` or ``~/.cache/uuv-cosim``
    (the XDG base directory rule: a relative XDG path is ignored)."""
    explicit = os.environ.get(CACHE_VARIABLE)
    if explicit:
        return Path(explicit).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME", "")
    return (Path(xdg) if os.path.isabs(xdg) else Path.home() / ".cache") / "uuv-cosim"


def set_aside(folder):
    """Remove ``folder`` (of the cache) by renaming it to a hidden name first: a reader never
    sees it half removed. Already gone, or not to be renamed: nothing is done."""
    try:
        gone = Path(tempfile.mkdtemp(dir=folder.parent, prefix=f".{folder.name}.", suffix=".removed"))
        os.replace(folder, gone)
    except OSError:
        return
    shutil.rmtree(gone, ignore_errors=True)


def prune_entries(folder, record, kept, remove=set_aside):
    """Of the entries of a cache ``folder`` (each a folder whose file ``record`` is touched when
    it is used), keep the ``kept`` used last and hand the others to ``remove``; remove the
    hidden folders of processes killed while writing one (older than :data:`ABANDONED_AFTER_S`)."""
    entries, now = [], time.time()
    for path in folder.iterdir():
        with contextlib.suppress(OSError):
            if not path.name.startswith("."):
                entries.append(((path / record).stat().st_mtime, path))
            elif now - path.stat().st_mtime > ABANDONED_AFTER_S:
                shutil.rmtree(path, ignore_errors=True)
    for _, path in sorted(entries, reverse=True)[kept:]:
        remove(path)


class Kept(dict):
    """What this process keeps of what it computed, at most ``size`` values (when full, all
    are forgotten: a process uses a few files and FMUs). Values are shared: never changed."""

    def __init__(self, size):
        super().__init__()
        self.size = size

    def keep(self, key, value):
        if len(self) >= self.size:
            self.clear()
        self[key] = value


class FileMemo:
    """What this process computed from a file's bytes, kept while it is the same file
    unchanged: the same device, inode, size and modification time, a time at least
    :data:`SETTLED_NS` before it was computed (as git's index trusts a file's stat: a file
    written again within the clock's tick may keep its time, so a file that new is read
    every time). At most ``kept`` files (:class:`Kept`)."""

    def __init__(self, compute, kept):
        self.compute, self._values = compute, Kept(kept)

    def __call__(self, path):
        status = os.stat(path)
        key = (status.st_dev, status.st_ino, status.st_size, status.st_mtime_ns)
        if key in self._values:
            return self._values[key]
        value = self.compute(path)
        if time.time_ns() - status.st_mtime_ns > SETTLED_NS:
            self._values.keep(key, value)
        return value


def _sha256(path):
    with open(path, "rb") as file:
        return hashlib.file_digest(file, "sha256").hexdigest()


# The SHA-256 of the file at ``path``, in hexadecimal (a file hashed before and unchanged: not read again).
file_digest = FileMemo(_sha256, kept=256)


def refuse_link(path):
    """OutputError if ``path`` is a symbolic link (dangling or not): writing there
    would change a file elsewhere, or create one outside the output folder."""
    path = Path(path)
    if path.is_symlink():
        raise OutputError(f"{path} is a symbolic link (to {os.readlink(path)}); refusing to write through it: "
                          "remove it or choose another folder")


def hidden_twin(path):
    """A new, empty file beside ``path`` with a hidden name and ``path``'s suffix
    (numpy and scipy add a suffix a name lacks)."""
    path = Path(path)
    handle, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=PARTIAL + path.suffix)
    try:
        os.fchmod(handle, 0o666 & ~_umask())  # the permissions open() would give, not mkstemp's 0600
    finally:
        os.close(handle)
    return Path(name)


def _umask():
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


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


@contextlib.contextmanager
def written_aside(out_dir):
    """Yield a hidden folder inside ``out_dir`` for a writer that takes a folder (a
    report and its figures); when the block ends without an error, rename every file
    it holds into the same place under ``out_dir`` (links there refused); always
    remove the hidden folder, so a failure leaves ``out_dir`` as it was."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(dir=out_dir, prefix=".staging."))
    try:
        yield staging
        files = sorted(path for path in staging.rglob("*") if path.is_file())
        for path in files:
            refuse_link(out_dir / path.relative_to(staging))
        for path in files:
            destination = out_dir / path.relative_to(staging)
            destination.parent.mkdir(parents=True, exist_ok=True)
            os.chmod(path, 0o666 & ~_umask())
            os.replace(path, destination)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
