"""Archives unpacked once and kept in the user's cache folder (``unpacked/``), named by
the SHA-256 of what they unpack: a .ssp whole (``systems/``), and an FMU as a process
with its own interpreter loads it (``fmus/``: all but the Python it carries,
:func:`cosim.fmu.runtime.needed_in_a_python_host`).

Every run, sweep worker and report worker loads a system. Unpacked afresh, our .ssp
(24 MB: six FMUs that carry CPython) and the Python side of its FMUs took about a sixth
of a second each time, and removing them again a twentieth. Named by their content, the
folders serve every archive of the same bytes, wherever it lies and whatever its name,
and no other.

An archive is unpacked into a hidden folder beside its entry and renamed into place
whole (atomic on POSIX), so a folder under an entry's name is complete; when two
processes unpack the same archive at once the first rename stands and the other removes
its own folder. The entry's record (:data:`RECORD`, written last) holds the size of every
file unpacked, checked (a stat each) whenever the entry is taken: a damaged entry (a file
removed or cut short) is warned of, removed unless in use, and unpacked again. It also holds
the SHA-256 of each FMU of a .ssp, so a run's manifest names its FMUs without hashing them again.

An entry in use is never removed: its user holds a shared lock (``flock``) on the record
as long as it holds the :class:`Unpacked` (a system as long as it is loaded, an
execution's FMUs until it terminates: an FMU reads its resources again at every reset).
Storing an entry prunes the others to the :data:`KEPT_ENTRIES` of its kind used last,
each taken with an exclusive lock first, which an entry in use refuses. Where the cache
folder cannot be written, the archive is unpacked into a temporary folder that
:meth:`Unpacked.close` removes.
"""
import contextlib
import errno
import fcntl
import hashlib
import json
import os
import shutil
import tempfile
import warnings
import zipfile
from pathlib import Path

from ..errors import BuildCacheWarning
from ..files import Kept, cache_folder, file_digest, prune_entries, set_aside

RECORD = "unpacked.json"
KEPT_ENTRIES = {"systems": 4, "fmus": 32}  # about 24 MB a system, 1 MB an FMU
KEY_LENGTH = 32
_kept_names = Kept(64)  # (SHA-256 of an FMU, include) -> the names of its members that include keeps


class Unpacked:
    """An unpacked archive: its ``folder``, the SHA-256 of each FMU in it (``fmu_digests``:
    {path in the archive: digest}), and the lock that keeps it while it is used."""

    def __init__(self, folder, fmu_digests, lock=None):
        self.folder, self.fmu_digests, self._lock = Path(folder), fmu_digests, lock

    def close(self):
        """Let the entry go (a temporary folder: removed)."""
        if self._lock is None:
            shutil.rmtree(self.folder, ignore_errors=True)
        else:
            self._lock.close()


def unpacked_system(archive, path, digest=None):
    """The .ssp ``archive`` (an open ZipFile of the file ``path``, already checked)
    unpacked whole; ``digest``: the file's SHA-256 if the caller has it."""
    def unpack(folder):
        archive.extractall(folder)
        return {name: file_digest(folder / name) for name in archive.namelist() if name.lower().endswith(".fmu")}
    return _unpacked("systems", digest or file_digest(path), unpack)


def unpacked_fmu(path, digest=None, include=None):
    """The FMU at ``path`` unpacked by fmpy's ``extract``, with the members ``include`` (a
    test of a member's name) keeps; ``digest``: the file's SHA-256 if the caller has it."""
    from fmpy import extract
    digest = digest or file_digest(path)
    names = _kept_names.get((digest, include))
    if names is None:  # the same bytes keep the same names: listed once per process
        with zipfile.ZipFile(path) as archive:
            names = [name for name in archive.namelist() if include is None or include(name)]
        _kept_names.keep((digest, include), names)
    # the names kept are part of the key: another rule of what to keep is another entry
    key = hashlib.sha256("\n".join([digest, *names]).encode()).hexdigest()

    def unpack(folder):
        extract(path, unzipdir=folder, include=include)
        return {}
    return _unpacked("fmus", key, unpack)


def _unpacked(kind, key, unpack):
    """The entry ``key`` of ``kind``, unpacked by ``unpack(folder)`` (which returns the FMU
    digests to record) if there is none yet, and locked for use."""
    entries = cache_folder() / "unpacked" / kind
    entry = entries / key[:KEY_LENGTH]
    for _ in range(3):  # an entry pruned between finding it and locking it is unpacked again
        found = _locked(entry)
        if found is not None:
            return found
        try:
            _store(entries, entry, unpack)
        except OSError:
            break
    return _unpacked_aside(unpack)


def _locked(entry):
    """The entry at ``entry`` with a shared lock on its record; None if there is none, it was
    removed while it was locked, or it is damaged (then removed unless in use, with a warning)."""
    try:
        lock = open(entry / RECORD, "rb")
    except OSError:
        if entry.is_dir():  # a folder without its record: nobody can hold it (the lock is on the record)
            _damaged(entry, f"its record {RECORD} is missing")
            set_aside(entry)
        return None
    try:
        fcntl.flock(lock, fcntl.LOCK_SH)
        if os.fstat(lock.fileno()).st_ino != os.stat(entry / RECORD).st_ino:
            raise FileNotFoundError(entry)  # set aside while we waited for the lock
    except OSError:
        lock.close()
        return None
    record, problem = _checked_record(entry, lock)
    if problem is None:
        with contextlib.suppress(OSError):
            os.utime(entry / RECORD)  # used now: kept by the pruning
        return Unpacked(entry, record["fmus"], lock)
    lock.close()
    _damaged(entry, problem)
    _remove_unused(entry)
    return None


def _damaged(entry, problem):
    warnings.warn(f"unpacked archive {entry} is damaged ({problem}); unpacking it again",
                  BuildCacheWarning, stacklevel=6)


def _checked_record(entry, lock):
    """(the entry's record, None), or (None, what is wrong with the entry): a file it
    unpacked missing or not of the size it was unpacked with (a stat each, not a hash)."""
    try:
        record = json.loads(lock.read())
        if not isinstance(record.get("fmus"), dict):
            raise ValueError("no FMU digests")
        for name, size in record["files"].items():
            if os.stat(entry / name).st_size != size:
                return None, f"{name} is not the size it was unpacked with"
        return record, None
    except FileNotFoundError as error:
        return None, f"{error.filename} is missing"
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as error:
        return None, f"its record {RECORD} does not read ({error})"


def _store(entries, entry, unpack):
    """Unpack into a hidden folder of ``entries`` and rename it to ``entry``; prune."""
    entries.mkdir(parents=True, exist_ok=True)
    aside = Path(tempfile.mkdtemp(dir=entries, prefix=f".{entry.name}.", suffix=".partial"))
    try:
        record = {"fmus": unpack(aside), "files": {path.relative_to(aside).as_posix(): path.stat().st_size
                                                   for path in aside.rglob("*") if path.is_file()}}
        (aside / RECORD).write_text(json.dumps(record, indent=1, sort_keys=True) + "\n", encoding="utf-8")
        try:
            os.rename(aside, entry)
        except OSError as error:
            if error.errno not in (errno.EEXIST, errno.ENOTEMPTY):
                raise
            # another process unpacked the same archive first: the same files, so its entry stands
        prune_entries(entries, RECORD, KEPT_ENTRIES[entries.name], _remove_unused)
    finally:
        shutil.rmtree(aside, ignore_errors=True)


def _unpacked_aside(unpack):
    """The archive unpacked into a temporary folder (the cache folder cannot be written)."""
    folder = Path(tempfile.mkdtemp(prefix="uuv_cosim_unpacked_"))
    try:
        return Unpacked(folder, unpack(folder))
    except BaseException:
        shutil.rmtree(folder, ignore_errors=True)
        raise


def _remove_unused(entry):
    """Remove ``entry`` unless someone holds it (its record locked): renamed to a hidden
    name under the exclusive lock first, so a user never finds it half removed."""
    try:
        lock = open(entry / RECORD, "rb")
    except OSError:
        return
    with lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:  # in use
            return
        set_aside(entry)
