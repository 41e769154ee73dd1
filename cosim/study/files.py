"""How a sweep writes its files, so that a crash, a kill or a full disk never leaves a
torn file under a result's name: a whole file (manifest.json, a trace, a plot, the
sorted sweep.csv) is written beside its destination and renamed into place; a row
of sweep.csv is appended in one write, and cut off again if that write fails."""
import csv
import errno
import io
import os
from contextlib import contextmanager
from pathlib import Path

from ..files import hidden_twin, refuse_link


@contextmanager
def written_aside(path):
    """Yields a hidden path beside ``path`` to write (:func:`cosim.files.hidden_twin`, the
    one write-aside rule); renamed to ``path`` when the block ends without an error, removed
    otherwise (``path`` is then untouched). A link at ``path`` is refused, never written
    through. An OSError names ``path``, the file meant, not the hidden one."""
    path = Path(path)
    refuse_link(path)
    aside = None
    try:
        aside = hidden_twin(path)
        yield aside
        refuse_link(path)
        os.replace(aside, path)
    except OSError as error:
        if aside is not None:
            aside.unlink(missing_ok=True)
        raise OSError(error.errno, error.strerror or str(error), str(path)) from None
    except BaseException:
        if aside is not None:
            aside.unlink(missing_ok=True)
        raise


def write_text(path, text):
    with written_aside(path) as aside:
        aside.write_text(text, encoding="utf-8")


def csv_text(header, rows):
    """CSV text of rows (lists), with the header when one is given."""
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    if header is not None:
        writer.writerow(header)
    writer.writerows(rows)
    return buffer.getvalue()


class RowAppender:
    """Appends whole lines to a file: each in one write, and on a failed or short
    write (a full disk) the file is cut back to its last whole line before the error
    is raised, so a reader finds only whole rows."""

    def __init__(self, path, header=None):
        self.path = Path(path)
        self.fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT | (0 if header is None else os.O_TRUNC),
                          0o666)
        if header is not None:
            self.append(header)

    def append(self, text):
        data = text.encode("utf-8")
        size = os.fstat(self.fd).st_size
        try:
            written = os.write(self.fd, data)
            if written != len(data):
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(self.path))  # the rest did not fit
        except OSError as error:
            os.ftruncate(self.fd, size)
            raise OSError(error.errno, error.strerror, str(self.path)) from None

    def close(self):
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None
