"""Output files written whole or not at all: a temporary file beside the target, then a rename.

A kill at any instant leaves either the previous file or the new one, never a half-written one,
and at most one temporary file (named `.<name>.partial-<pid>`), which `remove_partials` clears
once its writer is gone. A write that fails (a full disk, a read-only folder) raises WriteError,
whose message names the path and what to do.
"""

from contextlib import contextmanager
import errno
import os
from pathlib import Path
import shutil

PARTIAL = '.partial-'
FULL = (errno.ENOSPC, errno.EDQUOT)
DENIED = (errno.EACCES, errno.EPERM, errno.EROFS)
SKEW_S = 2.0  # file times may lag the clock process start times are read from by this [s]


class WriteError(OSError):
    """A file or folder could not be written; the message names it and what to do."""

    def __str__(self):
        return self.strerror


def write_error(error, path):
    """A WriteError naming `path` for the OSError `error` (a WriteError is returned as is)."""
    if isinstance(error, WriteError):
        return error
    reason = error.strerror or str(error)
    if error.errno in FULL:
        advice = ('free space on its file system, or write elsewhere (another --out or '
                  '--bags folder), then rerun the same command: what was finished is kept')
    elif error.errno in DENIED:
        advice = 'check that its folder is writable, or write elsewhere'
    else:
        advice = 'check the folder, or write elsewhere'
    return WriteError(error.errno, f'cannot write {path}: {reason}; {advice}')


@contextmanager
def writing(path):
    """Turn an OSError raised inside the block into a WriteError naming `path`."""
    try:
        yield
    except OSError as error:
        raise write_error(error, path) from error


def partial_path(path):
    """The temporary name a file or folder is written under before it is renamed to `path`."""
    path = Path(path)
    return path.with_name(f'.{path.name}{PARTIAL}{os.getpid()}')


def partial_pid(path):
    """The writer's pid in a temporary name of fjr's naming (`.<name>.partial-<pid>`), or None."""
    name = Path(path).name
    head, sep, pid = name.rpartition(PARTIAL)
    if not (name.startswith('.') and sep and len(head) > 1 and pid.isdigit()):
        return None
    return int(pid)


def replace_from_partial(partial, path):
    """Rename the finished `partial` to `path` (atomic on one filesystem)."""
    os.replace(partial, path)


def write_text(path, text):
    """Write `text` (UTF-8) to `path` atomically (WriteError naming `path` if that fails)."""
    tmp = partial_path(path)
    try:
        with writing(path):
            tmp.write_text(text, encoding='utf-8')
            replace_from_partial(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_bytes_with(path, write):
    """Call `write(file)` on a binary file that becomes `path` atomically once it returns."""
    tmp = partial_path(path)
    try:
        with writing(path):
            with open(tmp, 'wb') as f:
                write(f)
            replace_from_partial(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def make_folder(folder):
    """`mkdir -p folder` (WriteError naming it if that fails)."""
    with writing(folder):
        Path(folder).mkdir(parents=True, exist_ok=True)


def save_figure(fig, path, **options):
    """`fig.savefig(path)` atomically (the format from the suffix of `path`)."""
    fmt = Path(path).suffix.lstrip('.') or None
    write_bytes_with(path, lambda f: fig.savefig(f, format=fmt, **options))


def check_output_file(path):
    """Refuse an output file whose folder does not exist or cannot be written, naming it."""
    folder = Path(path).resolve().parent
    if not folder.is_dir():
        raise OSError(f'--out {path}: the folder {folder} does not exist')
    if not os.access(folder, os.W_OK):
        raise OSError(f'--out {path}: the folder {folder} is not writable')


def _start_time(pid):
    """When process `pid` started [s since the epoch, up to 1 s early], or None if unknown."""
    try:
        stat = Path(f'/proc/{pid}/stat').read_text()
        boot = next(line for line in Path('/proc/stat').read_text().splitlines()
                    if line.startswith('btime '))
    except (OSError, StopIteration):
        return None
    ticks = int(stat.rpartition(')')[2].split()[19])  # field 22, starttime
    return int(boot.split()[1]) + ticks / os.sysconf('SC_CLK_TCK')


def writer_gone(pid, path):
    """Whether the process `pid` that wrote `path` is gone.

    It is gone if no process has that pid, or if the process that has it now started after
    `path` was last modified (the pid was reused: a writer starts before it writes).
    """
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        pass  # it exists, another user's
    started = _start_time(pid)
    try:
        modified = os.lstat(path).st_mtime
    except FileNotFoundError:
        return False  # its writer renamed or removed it meanwhile
    return started is not None and started > modified + SKEW_S


def remove_partials(folder):
    """Delete the temporary files and folders of writers that are gone, in the tree `folder`.

    Those of a live process (another study's, a worker's, another fjr tool's) are kept.
    """
    folder = Path(folder)
    if not folder.is_dir():
        return []
    removed = []
    for path in sorted(folder.rglob(f'.*{PARTIAL}*')):
        pid = partial_pid(path)
        if pid is None or not path.exists() or not writer_gone(pid, path):
            continue
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        else:
            path.unlink()
        removed.append(path)
    return removed
