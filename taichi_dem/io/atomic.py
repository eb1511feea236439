"""Whole files or none: how the run folder's files are written so that a kill at any
moment, or a write that fails (a full disk, a file-size limit), never leaves a file
that a reader trips on.

- :func:`write_file` writes a whole file (a frame, the .pvd, run.json, case.toml) to
  ``NAME.tmp`` beside it and renames it over ``NAME``: a reader sees the previous file
  or the new one, whole.  A failed write removes its ``.tmp``.
- :class:`LineAppender` appends lines (a CSV table's rows), each in one write; a
  failed write cuts the file back to its last whole line.  A kill inside a write can
  still leave a last line without its newline; the table's reader drops such a line
  (run_folder.read_csv).

Every failure is raised as an OSError naming the file the user asked for (not the
``.tmp``), so that the command line reports it in one line (cli.py).
"""
from __future__ import annotations

import contextlib
import io
import os
from pathlib import Path

TMP_SUFFIX = ".tmp"


def temporary_path(path: Path) -> Path:
    """Where :func:`write_file` writes ``path`` before renaming it."""
    return path.with_name(path.name + TMP_SUFFIX)


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view):]


def _remove(path: Path) -> None:
    try:
        path.unlink()
    except OSError:
        pass


class _Descriptor(io.RawIOBase):
    """A raw file over a descriptor whose writes go through :func:`_write_all`
    (os.write), so that every byte of an atomic file takes one path to the disk."""

    def __init__(self, fd: int):
        self.fd = fd

    def writable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return True

    def write(self, data) -> int:
        _write_all(self.fd, bytes(data))
        return len(data)

    def seek(self, offset: int, whence: int = os.SEEK_SET) -> int:
        return os.lseek(self.fd, offset, whence)

    def tell(self) -> int:
        return os.lseek(self.fd, 0, os.SEEK_CUR)


@contextlib.contextmanager
def replacing(path, durable: bool = False):
    """A binary file to write ``path``'s new content into: written to ``NAME.tmp`` and
    renamed over ``path`` when the block ends, removed if it fails (also for content
    too big to hold in memory first, such as a checkpoint).  ``durable``: flush to the
    disk before the rename (a power cut then leaves the old file or the new one too; a
    kill never needs it)."""
    path = Path(path)
    tmp = temporary_path(path)
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)
        try:
            with io.BufferedWriter(_Descriptor(fd)) as fh:
                yield fh
            if durable:
                os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, path)
    except OSError as exc:
        _remove(tmp)
        raise OSError(exc.errno, exc.strerror, str(path)) from None
    except BaseException:
        _remove(tmp)
        raise


def write_file(path, data: bytes | str, durable: bool = False) -> None:
    """Replace ``path`` with ``data`` (str is written as UTF-8) atomically (:func:`replacing`)."""
    if isinstance(data, str):
        data = data.encode("utf-8")
    with replacing(path, durable) as fh:
        fh.write(data)


class LineAppender:
    """A file that grows by whole lines.  ``fresh``: start it empty, else append."""

    def __init__(self, path, fresh: bool = True):
        self.path = Path(path)
        flags = os.O_WRONLY | os.O_CREAT | os.O_APPEND | (os.O_TRUNC if fresh else 0)
        try:
            self._fd = os.open(self.path, flags, 0o666)
            self._size = os.fstat(self._fd).st_size
        except OSError as exc:
            raise OSError(exc.errno, exc.strerror, str(self.path)) from None

    def append(self, text: str) -> None:
        """Append ``text`` (whole lines, each ending in a newline) in one write."""
        data = text.encode("utf-8")
        try:
            _write_all(self._fd, data)
        except OSError as exc:
            try:
                os.ftruncate(self._fd, self._size)  # back to the last whole line
            except OSError:
                pass
            raise OSError(exc.errno, exc.strerror, str(self.path)) from None
        self._size += len(data)

    def close(self) -> None:
        if getattr(self, "_fd", None) is not None:
            os.close(self._fd)
            self._fd = None

    def __del__(self) -> None:  # a table never closed (a test's, a crashed run's) frees its descriptor
        self.close()
