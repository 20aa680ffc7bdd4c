"""Reading user files and writing output files, every problem as one InputError line.

Every verb that writes a file (`plan --out`, `show -o`, `simulate -o`, `compare -o`,
`reach -o`, `bench --plot`, `bag record`, the planner node's plans) goes through
`check_output_file` before its work starts and `atomic_output` when it writes, so that:

- only a regular file (or a path that does not exist yet) is written; a device, FIFO,
  socket or directory is refused, before planning, not after;
- a symbolic link is followed: its target is written and the link stays (as `cp` and
  shell redirection do); a link to a device or a directory is refused like the device;
- the directory is probed by creating a temporary file in it (`os.access` answers yes for
  root on a read-only mount and knows nothing of ACLs), so an unwritable place is one
  line before the work, not a traceback after it;
- the data goes to a temporary file next to the target, then `os.replace`: a reader never
  sees half a file and a failed write leaves the old file as it was;
- an existing file keeps its permission bits; a new one gets 0666 minus the umask, as
  `open()` would give it.

Reading (`read_text`) accepts regular files only (a FIFO would block, a device never end),
bounded in size, as UTF-8 text.
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path

from certgrasp_ros.errors import InputError

MAX_INPUT_BYTES = 8_000_000  # larger than any plan, object or camera file (~50 kB)


class OutputWriteError(InputError):
    """The output could not be written although its checks passed (disk full, removed
    directory, quota): callers holding a result worth keeping catch this one."""


def read_text(path: str | os.PathLike, what: str = "file", max_bytes: int = MAX_INPUT_BYTES) -> str:
    """The UTF-8 text of a regular file of at most `max_bytes`; InputError otherwise."""
    path = Path(path)
    try:
        info = os.stat(path)
    except FileNotFoundError:
        raise InputError(f"{what} not found: {path}") from None
    except OSError as exc:
        raise InputError(f"cannot read {what} {path}: {exc.strerror or exc}") from None
    if not stat.S_ISREG(info.st_mode):
        raise InputError(f"{what} {path} is {_kind(info.st_mode)}, not a regular file")
    if info.st_size > max_bytes:
        raise InputError(
            f"{what} {path} is {info.st_size / 1e6:.1f} MB, larger than the "
            f"{max_bytes / 1e6:.1f} MB accepted"
        )
    try:
        with open(path, "rb") as handle:
            data = handle.read(max_bytes + 1)
    except OSError as exc:
        raise InputError(f"cannot read {what} {path}: {exc.strerror or exc}") from None
    if len(data) > max_bytes:  # grew since the stat
        raise InputError(f"{what} {path} is larger than the {max_bytes / 1e6:.1f} MB accepted")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"{what} {path} is not UTF-8 text (byte {exc.start})") from None


def check_output_file(
    path: str | os.PathLike, what: str = "output", suffixes: tuple[str, ...] | None = None
) -> Path:
    """The file `atomic_output(path)` will write (symlinks followed), after checking that it
    is a regular file or absent and that its directory (or the nearest existing ancestor,
    which the write creates the rest of) accepts a new file."""
    given = Path(path)
    if not str(path).strip():
        raise InputError(f"{what}: empty file name")
    if suffixes is not None and given.suffix.lower() not in suffixes:
        raise InputError(f"{what} must end in {', '.join(suffixes)}: {given.name}")
    target = Path(os.path.realpath(given))
    via = f" (the target of the link {given})" if os.path.islink(given) else ""
    try:
        info = os.stat(target)
    except FileNotFoundError:
        info = None
    except OSError as exc:  # a symlink loop, a path through a file
        raise InputError(f"cannot write {what} {given}: {exc.strerror or exc}") from None
    if info is not None and not stat.S_ISREG(info.st_mode):
        raise InputError(
            f"{what} {target}{via} is {_kind(info.st_mode)}; refusing to replace "
            "it (give a regular file name)"
        )
    _probe_directory(target.parent, what)
    return target


def check_new_directory(path: str | os.PathLike, what: str = "output directory") -> Path:
    """A directory to be created by the writer (a rosbag2): it must not exist yet, even as
    a dangling link, and its parent must accept it."""
    path = Path(path)
    if not str(path).strip():
        raise InputError(f"{what}: empty name")
    if os.path.lexists(path):
        raise InputError(f"{what} {path} already exists (choose a new name)")
    _probe_directory(Path(os.path.realpath(path.parent if str(path.parent) else ".")), what)
    return path


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike, what: str = "output") -> Iterator[Path]:
    """Yield a temporary path next to the target; on success it replaces the target.

    The temporary name ends in the target's suffix, so writers that pick a format by the
    extension (matplotlib) write the right one. Any OSError, here or in the writer, is an
    OutputWriteError naming the target.
    """
    target = check_output_file(path, what)
    try:
        mode = stat.S_IMODE(os.stat(target).st_mode)
    except FileNotFoundError:
        mode = 0o666 & ~_umask()
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(
            prefix=f".{target.name}.", suffix=target.suffix, dir=target.parent
        )
        os.close(fd)
    except OSError as exc:
        raise OutputWriteError(f"cannot write {what} {path}: {exc.strerror or exc}") from None
    tmp = Path(tmp_name)
    try:
        yield tmp
        os.chmod(tmp, mode)
        os.replace(tmp, target)
    except OSError as exc:
        raise OutputWriteError(f"cannot write {what} {path}: {exc.strerror or exc}") from None
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def write_text(path: str | os.PathLike, text: str, what: str = "output") -> Path:
    """Write `text` (UTF-8) to `path` through `atomic_output`; returns the file written."""
    with atomic_output(path, what) as tmp:
        with open(tmp, "w", encoding="utf-8") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
    return Path(os.path.realpath(path))


def write_with(
    path: str | os.PathLike, writer: Callable[..., object], *args, what: str = "output", **kwargs
) -> Path:
    """Run `writer(temporary_path, *args, **kwargs)` (a figure's savefig, say) through
    `atomic_output`; returns the file written."""
    with atomic_output(path, what) as tmp:
        writer(tmp, *args, **kwargs)
    return Path(os.path.realpath(path))


def _probe_directory(directory: Path, what: str) -> None:
    existing = directory
    while not existing.exists():
        if existing.parent == existing:
            break
        existing = existing.parent
    if not existing.is_dir():
        raise InputError(f"cannot write {what}: {existing} is not a directory")
    try:
        fd, probe = tempfile.mkstemp(prefix=".certgrasp-write-test.", dir=existing)
    except OSError as exc:
        raise InputError(f"cannot write {what} in {existing}: {exc.strerror or exc}") from None
    os.close(fd)
    os.unlink(probe)


def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISFIFO(mode):
        return "a FIFO"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def _umask() -> int:
    """The process umask without changing it (os.umask sets it, racing other threads)."""
    try:
        with open("/proc/self/status", encoding="ascii") as handle:
            for line in handle:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    return 0o022
