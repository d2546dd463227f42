"""Creating output files: the one helper every command and the recorder use.

The rules (issue 12): an existing file is not overwritten unless asked (``force``); a symlink is
never followed when an output is created (a link named as the output is replaced itself, with
``force``, never its target); an output is compared with the inputs by identity (``st_dev``,
``st_ino``: a hard link or another spelling of the input is the input); a file written in one go
is written under a temporary name in the same directory and renamed onto its name when complete,
so a failure never leaves half a file under the name asked for.

Two ways to create one:

* :func:`create_output` (a context manager): temporary name, then rename; for everything written
  in one go (CSV tables, plots, a recovered MCAP file).
* :func:`open_exclusive`: the name itself, created exclusively (``O_CREAT | O_EXCL |
  O_NOFOLLOW``); for the recorder, whose file must carry its name while it grows, so that a
  crash leaves a recoverable recording where the user looks for it.

Errors are :class:`OutputError` (an ``OSError``) with a one-line reason that names the path.
"""

from __future__ import annotations

import errno
import io
import os
import stat
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Iterable, Iterator

#: Flags of every output created here: never through a symlink, never onto an existing name.
_CREATE = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0) | \
    getattr(os, "O_CLOEXEC", 0)


class OutputError(OSError):
    """An output cannot be created; ``str()`` is one line naming the path and the reason."""

    def __init__(self, path: str | Path, reason: str, code: int = errno.EINVAL):
        super().__init__(code, reason, str(path))
        self.path = str(path)
        self.reason = reason

    def __str__(self) -> str:
        return f"{self.path}: {self.reason}"


def _identity(path: str | Path) -> tuple[int, int] | None:
    try:
        info = os.stat(path)
    except OSError:
        return None
    return info.st_dev, info.st_ino


def check_output(path: str | Path, *, force: bool = False, inputs: Iterable[str | Path] = ()
                 ) -> Path:
    """Check, before any work, that ``path`` may be created; returns it as a Path.

    Refused: an existing name (file, symlink, anything) unless ``force``; a directory always; a
    name that is one of ``inputs`` (same device and inode, through any link); a missing or
    non-directory parent.
    """
    path = Path(path)
    try:
        info = os.lstat(path)
    except FileNotFoundError:
        info = None
    except OSError as exc:
        raise OutputError(path, exc.strerror or str(exc), exc.errno or errno.EINVAL) from None
    target = _identity(path)
    for source in inputs:
        if target is not None and target == _identity(source):
            raise OutputError(path, f"is the input {str(source)!r} itself (the same file): "
                              "choose another output", errno.EEXIST)
    if info is not None:
        if stat.S_ISDIR(info.st_mode):
            raise OutputError(path, "is a directory", errno.EISDIR)
        if not (stat.S_ISREG(info.st_mode) or stat.S_ISLNK(info.st_mode)):
            # A device (/dev/full), a pipe, a socket: replacing it would remove it.
            raise OutputError(path, "exists and is not a regular file", errno.EEXIST)
        if not force:
            kind = "a symlink" if stat.S_ISLNK(info.st_mode) else "a file"
            raise OutputError(path, f"already exists ({kind}); pass --force to replace it",
                              errno.EEXIST)
    parent = path.parent
    if not parent.is_dir():
        raise OutputError(path, f"the folder {str(parent)!r} does not exist", errno.ENOENT)
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(path, f"the folder {str(parent)!r} is not writable", errno.EACCES)
    return path


def _create(path: Path) -> int:
    try:
        return os.open(path, _CREATE, 0o666)
    except OSError as exc:
        raise OutputError(path, exc.strerror or str(exc), exc.errno or errno.EIO) from None


@contextmanager
def create_output(path: str | Path, *, force: bool = False, inputs: Iterable[str | Path] = (),
                  text: bool = False) -> Iterator[IO]:
    """Write ``path`` through a temporary file in its folder, renamed onto it on success.

    Yields a binary stream (``text=True``: UTF-8 text, ``newline=""``).  The temporary file is
    created with ``O_EXCL | O_NOFOLLOW`` and removed if the block raises.  Without ``force`` the
    rename is ``link`` + ``unlink``, which fails rather than replace a name that appeared
    meanwhile; with it, ``os.replace`` swaps the name (a symlink there is replaced, its target
    untouched).
    """
    path = check_output(path, force=force, inputs=inputs)
    temporary = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    fd = _create(temporary)
    try:
        with io.open(fd, "wb", closefd=True) as raw:
            stream = io.TextIOWrapper(raw, encoding="utf-8", newline="") if text else raw
            yield stream
            stream.flush()
            os.fsync(raw.fileno())
            if text:
                stream.detach()
        _commit(temporary, path, force)
    except BaseException:
        try:
            os.unlink(temporary)
        except OSError:
            pass
        raise


def _commit(temporary: Path, path: Path, force: bool) -> None:
    try:
        if force:
            os.replace(temporary, path)
        else:
            os.link(temporary, path, follow_symlinks=False)
            os.unlink(temporary)
    except FileExistsError:
        raise OutputError(path, "appeared while it was being written; pass --force to replace "
                          "it", errno.EEXIST) from None
    except OSError as exc:
        raise OutputError(path, exc.strerror or str(exc), exc.errno or errno.EIO) from None


def open_exclusive(path: str | Path, *, force: bool = False,
                   inputs: Iterable[str | Path] = ()) -> IO[bytes]:
    """Create ``path`` itself for writing (``O_CREAT | O_EXCL | O_NOFOLLOW``), binary.

    With ``force`` an existing name (a file or a symlink, never a directory) is unlinked first;
    a symlink's target is never opened.
    """
    path = check_output(path, force=force, inputs=inputs)
    if force:
        try:
            os.unlink(path)
        except FileNotFoundError:
            pass
        except OSError as exc:
            raise OutputError(path, exc.strerror or str(exc), exc.errno or errno.EIO) from None
    return io.open(_create(path), "wb", closefd=True)


def save_figure(fig, path: str | Path, *, force: bool = False,
                inputs: Iterable[str | Path] = (), dpi: float = 100) -> Path:
    """Write a matplotlib figure to ``path`` by :func:`create_output` (its format from the
    suffix, PNG without one)."""
    path = Path(path)
    with create_output(path, force=force, inputs=inputs) as stream:
        fig.savefig(stream, format=path.suffix.lstrip(".").lower() or "png", dpi=dpi)
    return path


def prepare_output_folder(folder: str | Path) -> Path:
    """A folder the command writes its own files into (``analyze --out``, ``reproduce --out``):
    created if missing (with its parents); refused if it is a file."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise OutputError(folder, "is not a folder", errno.ENOTDIR)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(folder, exc.strerror or str(exc), exc.errno or errno.EIO) from None
    return folder
