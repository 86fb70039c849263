"""Files in and out: atomic writes that clean up after killed writers, and reads of regular files only.

Atomic writes: the data goes to a temporary file beside the target, which is flushed, synced and
renamed over the target, so a reader never sees a half-written file and a crash leaves the old one
intact. A writer killed outright (SIGKILL, power loss) cannot remove its temporary file, so every
temporary file carries its writer's host and process id in its name,
``.<target>.solero-<host>-<pid>-<random>.tmp``, and is held under an exclusive ``flock`` while it is
written. The next write to the same target removes the temporary files of that target whose writer
is gone: written on this host, by a process that no longer exists, and not locked. A live writer's
file has a live process id and a held lock, so it is never removed; a file from another host (a
shared network folder) is left alone, since its process cannot be checked from here.

Reads: :func:`open_regular` opens a path only if it is a regular file (following symlinks), without
blocking on a FIFO, so a named pipe or a device such as ``/dev/zero`` is refused at once instead of
hanging or being read forever.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import re
import socket
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, BinaryIO

from .errors import FileFormatError

try:
    import fcntl
except ImportError:  # Windows: no flock, no stale-file cleanup (temporary files stay recognisable)
    fcntl = None  # type: ignore[assignment]

__all__ = ["atomic_write", "open_regular", "remove_stale_temporaries", "temporary_prefix"]

_TMP_SUFFIX = ".tmp"


def _host_tag() -> str:
    """8 hex digits naming this host (a hash: host names may hold characters a file name should not)."""
    return hashlib.sha1(socket.gethostname().encode("utf-8", "replace")).hexdigest()[:8]


def temporary_prefix(target: Path, pid: int | None = None) -> str:
    """The name every temporary file of ``target`` written by process ``pid`` (default: this one) starts with."""
    return f".{target.name}.solero-{_host_tag()}-{os.getpid() if pid is None else pid}-"


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # exists, owned by another user
    except OSError:
        return True  # cannot tell: keep the file
    return True


def remove_stale_temporaries(target: str | os.PathLike[str]) -> list[Path]:
    """Remove the temporary files of ``target`` left by writers that died; returns those removed.

    A file is removed only if its name is one of :func:`atomic_write`'s for this very target, it was
    written on this host by a process that no longer exists, and no process holds its lock. Anything
    else, a live writer's file above all, is left as it is. Does nothing where ``flock`` is missing.
    """
    if fcntl is None:
        return []
    target = Path(target)
    pattern = re.compile(
        re.escape(f".{target.name}.solero-{_host_tag()}-") + r"(?P<pid>[0-9]+)-[A-Za-z0-9_]+" + re.escape(_TMP_SUFFIX)
    )
    try:
        names = os.listdir(target.parent)
    except OSError:
        return []
    removed = []
    for name in names:
        m = pattern.fullmatch(name)
        if m is None:
            continue
        pid = int(m["pid"])
        if pid == os.getpid() or _pid_alive(pid):
            continue  # this process's own writes, or a writer that may still be running
        path = target.parent / name
        try:
            fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0))
        except OSError:
            continue  # gone already, a symlink, or not ours to open
        try:
            if not stat.S_ISREG(os.fstat(fd).st_mode):
                continue
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                continue  # locked: a live writer (a process id reused by another namespace, say)
            # Remove the very file we locked, not one renamed into its place meanwhile.
            if os.stat(path, follow_symlinks=False).st_ino == os.fstat(fd).st_ino:
                os.unlink(path)
                removed.append(path)
        except OSError:
            continue
        finally:
            os.close(fd)
    return removed


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike[str], mode: str = "w") -> Iterator[IO]:
    """Open a temporary file beside ``path``; on success it is flushed, synced and renamed over ``path``.

    On an exception the temporary file is removed and ``path`` is left as it was. Temporary files of
    ``path`` left by killed writers are removed first (see the module docstring).
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(target)
    fd, tmp = tempfile.mkstemp(prefix=temporary_prefix(target), suffix=_TMP_SUFFIX, dir=target.parent)
    try:
        if fcntl is not None:
            fcntl.flock(fd, fcntl.LOCK_EX)  # held until the file is closed, or its writer dies
        with os.fdopen(fd, mode) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


_KINDS = (
    (stat.S_ISDIR, "a directory"),
    (stat.S_ISFIFO, "a FIFO"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def _not_regular(p: Path, mode: int, expected: str) -> FileFormatError:
    kind = next((text for test, text in _KINDS if test(mode)), "not a regular file")
    via = f", through a symlink to {os.path.realpath(p)}" if p.is_symlink() else ""
    return FileFormatError(f"{p}: not a regular file ({kind}{via}); expected {expected}")


def open_regular(path: str | os.PathLike[str], expected: str = "a regular file") -> BinaryIO:
    """``path`` opened for binary reading, if it is a regular file (symlinks followed).

    The check is made on the opened file itself (no window for a swap), and the open does not block
    on a FIFO.

    Raises:
        FileNotFoundError: no such file.
        FileFormatError: a directory, FIFO, device or socket; the message names the path and what it
            is, and says what was ``expected``.
        OSError: the file cannot be opened (permissions).
    """
    p = Path(path)
    try:
        fd = os.open(p, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0))
    except FileNotFoundError:
        raise FileNotFoundError(f"{p}: no such file") from None
    except OSError as exc:
        # A socket cannot be opened at all (ENXIO): say what it is rather than why open failed.
        try:
            mode = os.stat(p).st_mode
        except OSError:
            raise exc from None
        if not stat.S_ISREG(mode):
            raise _not_regular(p, mode, expected) from None
        raise
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            raise _not_regular(p, mode, expected)
        if hasattr(os, "set_blocking"):
            os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise
