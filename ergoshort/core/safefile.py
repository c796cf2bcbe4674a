"""Writing files safely: the one owner of how the project writes an output (a leaf module: it
imports nothing of the project's).

- Every temp file is made by `tempfile` (O_EXCL, a name no one can guess) in the target's
  folder, never at a predictable name a link could be planted under; a library that writes
  a path itself (ezdxf, ifcopenshell) writes into a private temp folder made the same way.
- The final rename replaces whatever is at the target, a symbolic link included: nothing is
  written through a link.
- A file opened to append (`generate`'s output) is opened with O_NOFOLLOW: a link is refused.
- A device, a FIFO or a socket is written into, never replaced (commands refuse one unless
  --force).
"""
from __future__ import annotations

import errno
import os
import shutil
import stat
import tempfile
from pathlib import Path
from typing import Callable, Iterable


class LinkError(OSError):
    """An output or an input to copy is a symbolic link (the message names it)."""


def refuse_link_folder(folder, what: str = "output folder") -> None:
    """An output folder is never reached through a link: the files would land where it points."""
    if Path(folder).is_symlink():
        raise LinkError(errno.ELOOP, f"{folder}: is a symbolic link; the {what} is never reached through one "
                                     "(name the folder itself)")


def special_kind(p) -> str | None:
    """"character device", "block device", "FIFO" or "socket" where `p` is one (through links), else None."""
    try:
        mode = os.stat(p).st_mode
    except OSError:
        return None
    for test, name in ((stat.S_ISCHR, "character device"), (stat.S_ISBLK, "block device"),
                       (stat.S_ISFIFO, "FIFO"), (stat.S_ISSOCK, "socket")):
        if test(mode):
            return name
    return None


def _mode_for(path: Path) -> int:
    """The mode a plain `open` would give `path`: that of the file it replaces (not of a link's
    target), else the umask's."""
    try:
        st = os.lstat(path)
        if stat.S_ISREG(st.st_mode):
            return stat.S_IMODE(st.st_mode)
    except OSError:
        pass
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def atomic_write(path: str | os.PathLike, chunks: Iterable[str | bytes]) -> Path:
    """Write chunks (text or bytes) to a temp file beside `path`, then rename: readers never see
    half a file, and a link at `path` is replaced, not written through. A device, a FIFO or a
    socket is written into, never replaced."""
    path = Path(path)
    if not path.is_symlink() and special_kind(path):
        with open(path, "wb") as f:
            for c in chunks:
                f.write(c.encode("utf-8") if isinstance(c, str) else c)
        return path
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=_temp_prefix(path), dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            for c in chunks:
                f.write(c.encode("utf-8") if isinstance(c, str) else c)
        os.chmod(tmp, _mode_for(path))
        os.replace(tmp, path)
    except OSError as e:       # a full disk or a name too long: the error names the file, not the temp
        _unlink_quietly(tmp)
        raise OSError(e.errno, e.strerror, str(path)) from None
    except BaseException:
        _unlink_quietly(tmp)
        raise
    return path


def _temp_prefix(path: Path) -> str:
    """A temp name's start: short, so that a temp name fits wherever the final name does."""
    return f".{path.name[:32]}."


def _unlink_quietly(tmp) -> None:
    if os.path.lexists(tmp):
        os.unlink(tmp)


def write_via(path: str | os.PathLike, write: Callable[[Path], None]) -> Path:
    """`write(p)` writes a file at a path it is given (a library's own writer): it is given one
    in a private temp folder beside `path`, then the file is renamed onto `path` (replacing a
    link there, never writing through it)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    folder = Path(tempfile.mkdtemp(prefix=_temp_prefix(path), dir=path.parent))
    try:
        tmp = folder / f"out{path.suffix}"
        try:
            write(tmp)
        except OSError as e:
            raise OSError(e.errno, e.strerror, str(path)) from None
        except Exception as e:     # a library's writer that fails on a full disk without saying so
            raise OSError(errno.EIO, f"could not be written ({type(e).__name__}: {e}; is the disk full?)",
                          str(path)) from None
        if tmp.is_symlink() or not tmp.is_file():
            raise LinkError(errno.EINVAL, f"{path}: the writer left no regular file")
        os.chmod(tmp, _mode_for(path))
        try:
            os.replace(tmp, path)
        except OSError as e:
            raise OSError(e.errno, e.strerror, str(path)) from None
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    return path


def open_append(path: str | os.PathLike, encoding: str = "utf-8"):
    """`path` opened to append (created where missing), never through a symbolic link."""
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_APPEND | os.O_NOFOLLOW, 0o666)
    except OSError as e:
        if e.errno == errno.ELOOP:
            raise LinkError(errno.ELOOP, f"{path}: is a symbolic link; not writing through it "
                                         "(remove it, or choose another path)") from None
        raise
    return os.fdopen(fd, "a", encoding=encoding)


def copy_regular(src: str | os.PathLike, dst: str | os.PathLike) -> Path:
    """Copy the regular file `src` to `dst` (atomically); a link or another kind of file as
    `src` is refused, so a folder copied into the project brings nothing from elsewhere."""
    try:
        fd = os.open(src, os.O_RDONLY | os.O_NOFOLLOW)
    except OSError as e:
        if e.errno == errno.ELOOP:
            raise LinkError(errno.ELOOP, f"{src}: is a symbolic link; not copying what it points to") from None
        raise
    with os.fdopen(fd, "rb") as f:
        if not stat.S_ISREG(os.fstat(f.fileno()).st_mode):
            raise LinkError(errno.EINVAL, f"{src}: is not a regular file; not copying it")
        return atomic_write(dst, iter(lambda: f.read(1 << 20), b""))


def private_folder(parent: str | os.PathLike, name: str) -> Path:
    """A new folder in `parent` that no one else made (an unpredictable name, mode 0700), to
    build a folder in before it is renamed into place."""
    return Path(tempfile.mkdtemp(prefix=f".{name}.", dir=parent))
