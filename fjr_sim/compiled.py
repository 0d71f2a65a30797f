"""CasADi Functions compiled to C with the system compiler, cached on disk, called on numpy memory.

`compiled(f)` writes f's C with CasADi's code generator, builds a shared library with
`gcc -O1` and loads it with casadi.external. Libraries are cached under a hash of everything
that decides the binary (cache_key: the C text, compiler version, flags, CasADi version,
machine), so a process, a Dask worker or a node loads one in milliseconds. Without a C compiler
the Function runs in CasADi's virtual machine, which gives the same numbers, only slower
(docs/design.md §3). `c_library(name, source, flags)` builds and caches hand-written C the same
way and loads it with ctypes (fjr_sim.timed_sender; None without a compiler).

-O1 and no -march: -march=native enables fused multiply-add, which changes results in the last
bits; -O0 … -O3 without it agree bit for bit with each other and with the virtual machine.

The cache ($FJR_CACHE_DIR, else ~/.cache/fjr) runs code, so it is kept as strictly as ~/.ssh:

- The folder must belong to the user running fjr and be writable by no one else, and so must
  every file fjr reads from it; otherwise CacheError (a ConfigError: the command lines and nodes
  exit with code 2 and the message, before any trial runs) names it and the fix. fjr creates the
  folder with mode 0700. The folder is opened once per call and everything after goes through
  that descriptor, so renaming folders above it cannot swap it.
- `<key>.so` is loaded only if its bytes have the sha256 recorded in `<key>.so.sha256` (sha256sum
  format) when it was built. The bytes checked are the bytes loaded: they are written to a
  private copy in the folder, which is loaded and unlinked.
- A library without a recorded hash, with another hash, or not a regular file is rebuilt, with a
  warning naming it. A new build never writes into an existing file (which a process may have
  mapped: a truncated mapped file is SIGBUS): it is a new file, renamed over the name after its
  hash. If the loader refuses a verified library (a noexec mount, say), the Function runs in
  the virtual machine, with one warning.
- Builds happen in `<key>.<n>.<pid>@<host>.partial/` (the C text, gcc's temporary files and
  its output). The compiler runs in its own process group, under `timeout` with PR_SET_PDEATHSIG:
  if fjr dies, even by SIGKILL, the compiler and its children are killed; on an exception or
  Ctrl-C they are killed before it propagates. Each call removes the partials of this host's
  dead processes, never a live one's.
- A failed write or compile (a full disk: ENOSPC) is a CacheError naming the path and the fix.

This relies on Linux: /proc (the loaded copy's path, which processes live) and prctl.
"""

import contextlib
import ctypes
import errno
import functools
import hashlib
import itertools
import logging
import os
from pathlib import Path
import platform
import re
import shutil
import signal
import stat
import subprocess
import tempfile

import casadi as ca
import numpy as np

from fjr_sim.schema import ConfigError

FLAGS = ('-O1', '-fPIC', '-shared')
CACHE_ENV = 'FJR_CACHE_DIR'
PR_SET_PDEATHSIG = 1  # <linux/prctl.h>
STOP_S = 5.0  # wait for the compiler to end after SIGTERM, before SIGKILL [s]
PARTIAL = re.compile(r'.+\.(?P<pid>\d+)@(?P<host>[^@/]+)\.partial')
_READ = os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC
_CREATE = os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC
_FOLDER = os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC

_log = logging.getLogger(__name__)
_warned = set()
_serial = itertools.count()


class CacheError(ConfigError):
    """The compile cache is not safe to load from, or cannot be written; names the path and fix."""


def cache_dir():
    """Where compiled libraries live: $FJR_CACHE_DIR, else ~/.cache/fjr (XDG_CACHE_HOME)."""
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV])
    base = os.environ.get('XDG_CACHE_HOME') or Path.home() / '.cache'
    return Path(base) / 'fjr'


@functools.lru_cache(maxsize=1)
def compiler():
    """(path, version line) of the C compiler, or None when there is none."""
    cc = os.environ.get('CC') or shutil.which('gcc') or shutil.which('cc')
    if not cc:
        return None
    try:
        out = subprocess.run([cc, '--version'], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return None
    if out.returncode != 0:
        return None
    return cc, out.stdout.splitlines()[0] if out.stdout else cc


def _key(source, version, flags=FLAGS):
    """The cache key of C text `source` built by the compiler of `version` (24 hex digits)."""
    h = hashlib.sha256()
    for part in (source, version, ' '.join(flags), ca.__version__, platform.machine()):
        h.update(part.encode())
        h.update(b'\0')
    return h.hexdigest()[:24]


def c_source(f):
    """The C text CasADi's code generator writes for Function `f`."""
    with tempfile.TemporaryDirectory() as tmp:
        generator = ca.CodeGenerator(f'{f.name()}.c', {'with_header': False})
        generator.add(f)
        return Path(generator.generate(tmp + os.sep)).read_text()


def cache_key(f, source=None):
    """`<name>_<key>`: what names f's library in the cache (C text, compiler, flags, CasADi).

    Without a compiler the key still names the C text (the virtual machine runs the same
    expressions), with 'vm' in place of the compiler's version.
    """
    found = compiler()
    return f'{f.name()}_{_key(source or c_source(f), found[1] if found else "vm")}'


def compiled(f):
    """F compiled and loaded (cached), or f itself in the virtual machine without a compiler.

    CacheError if the cache folder or a file in it is not safe to load from, or a write or the
    compile fails (the rules are in the module docstring).
    """
    found = compiler()
    if found is None:
        _warn_once('compiler', "fjr: no C compiler (gcc) found; trials run in CasADi's virtual "
                   'machine (same results, slower). On Debian: apt-get install gcc')
        return f
    try:
        source = c_source(f)
    except OSError as error:  # CasADi does not report a failed write; the read back does
        raise CacheError(
            f'fjr: could not write the C text of {f.name()} under {tempfile.gettempdir()} '
            f'({error.strerror}; is the disk full?): free space there, or set TMPDIR to a '
            'private folder with room') from error
    return _cached(found[0], cache_key(f, source), f.name(), source, FLAGS,
                   lambda path, stem: _load(path, stem, f))


def c_library(name, source, flags):
    """Hand-written C text `source` built with `flags`, cached, loaded with ctypes.

    Cached as compiled()'s Functions are; None without a C compiler; CacheError as compiled().

    `flags` follow the source file on the compiler's command line (include folders, libraries).
    """
    found = compiler()
    if found is None:
        return None
    flags = (*FLAGS, *flags)
    return _cached(found[0], f'{name}_{_key(source, found[1], flags)}', name, source, flags,
                   lambda path, stem: ctypes.CDLL(path))


def _cached(cc, stem, name, source, flags, load):
    """`load(path, stem)` of <stem>.so: a verified one from the cache, else built.

    It is built from `source` (C file `name`.c) with `flags` by `cc`.
    """
    folder = cache_dir()
    fd = _open_folder(folder)
    try:
        _remove_dead_partials(fd, folder)
        data = _verified(fd, folder, stem)
        if data is None:
            data = _build(cc, fd, folder, stem, name, source, flags)
        return _loaded_copy(fd, folder, stem, data, load)
    finally:
        os.close(fd)


def check_cache_dir():
    """The cache folder, made if missing; CacheError now (not in a first trial) if it is unsafe.

    Nothing to check without a compiler. The study's command line calls it before it starts
    Dask workers, so that a refusal is one error line, not one per worker.
    """
    if compiler() is None:
        return None
    folder = cache_dir()
    os.close(_open_folder(folder))
    return folder


class _UnusableError(Exception):
    """A cached file that is not there as fjr wrote it (the message says how)."""


def _warn_once(topic, message):
    """Log `message` as a warning, the first time this process meets `topic` only."""
    if topic not in _warned:
        _warned.add(topic)
        _log.warning(message)


def _partial(what):
    """The name of this process's unfinished file or folder `what` (_remove_dead_partials)."""
    return f'{what}.{next(_serial)}.{os.getpid()}@{_host()}.partial'


def _host():
    """The name of this machine, as partial names carry it."""
    return platform.node() or 'localhost'


def _unwritable(path, error):
    """The CacheError of OSError `error` while writing `path`: what failed, what to do."""
    if error.errno in (errno.ENOSPC, errno.EDQUOT):
        fix = (f'free space on that disk, or set {CACHE_ENV} to a private folder on another '
               'one (mkdir -m 700 DIR)')
    else:
        fix = f'set {CACHE_ENV} to a private folder you can write (mkdir -m 700 DIR)'
    return CacheError(f'fjr compile cache: cannot write {path}: {error.strerror or error}; {fix}')


@contextlib.contextmanager
def _writing(path):
    """Turn an OSError in the block into the CacheError that names `path`."""
    try:
        yield
    except OSError as error:
        raise _unwritable(path, error) from error


def _check_owner(st, path, folder=False):
    """CacheError unless `st` (os.stat of `path`) is this user's and writable by no one else."""
    uid = os.geteuid()
    writers = ' and '.join(who for bit, who in ((0o020, 'group'), (0o002, 'others'))
                           if st.st_mode & bit)
    if st.st_uid != uid:
        problem = f'belongs to uid {st.st_uid}, not to you (uid {uid})'
    elif writers:
        problem = f'is writable by {writers} ({stat.filemode(st.st_mode)})'
    else:
        return
    if folder:
        fix = (f'chmod go-w {path}, or ' if st.st_uid == uid else '') + (
            f'set {CACHE_ENV} to a private folder of yours (mkdir -m 700 DIR)')
        raise CacheError(f'fjr compile cache: the folder {path} {problem}, so someone else '
                         f'could put code there that fjr would run; {fix}')
    raise CacheError(f'fjr compile cache: {path} {problem}: fjr will not load it; remove it '
                     f'(rm {path}) and fjr builds it again')


def _open_folder(folder):
    """A descriptor of the cache folder, made (mode 0700) if missing; CacheError if unsafe."""
    with _writing(folder):
        folder.parent.mkdir(parents=True, exist_ok=True)
        with contextlib.suppress(FileExistsError):
            os.mkdir(folder, 0o700)
        fd = os.open(folder, _FOLDER)
    try:
        _check_owner(os.fstat(fd), folder, folder=True)
    except CacheError:
        os.close(fd)
        raise
    return fd


def _alive(pid):
    """Whether process `pid` of this machine is running (a zombie is not)."""
    try:
        status = Path(f'/proc/{pid}/stat').read_text()
    except (FileNotFoundError, ProcessLookupError):
        return False
    except OSError:  # cannot tell: keep its partials
        return True
    return status.rpartition(')')[2].split()[0] not in ('Z', 'X')


def _remove_dead_partials(fd, folder):
    """Remove the partials <what>.<n>.<pid>@<host>.partial of this host's ended processes."""
    host = _host()
    with os.scandir(fd) as entries:
        stale = [(e, m['pid']) for e in entries if (m := PARTIAL.fullmatch(e.name))
                 and m['host'] == host and not _alive(int(m['pid']))]
    for entry, pid in stale:
        try:
            if entry.is_dir(follow_symlinks=False):
                shutil.rmtree(entry.name, dir_fd=fd)
            else:
                os.unlink(entry.name, dir_fd=fd)
        except FileNotFoundError:  # another process removed it first
            continue
        except OSError as error:
            _log.warning('fjr: could not remove %s: %s', folder / entry.name, error)
            continue
        _log.info('fjr: removed %s, left by process %s, which has ended', folder / entry.name, pid)


def _read(fd, folder, name):
    """The bytes of regular file `name` in folder fd, None if there is none.

    CacheError if it is not this user's or others can write it; _UnusableError if it is not a
    regular file.
    """
    try:
        file_fd = os.open(name, _READ, dir_fd=fd)
    except FileNotFoundError:
        return None
    except OSError as error:
        why = 'is a symbolic link' if error.errno == errno.ELOOP else f'is unreadable ({error})'
        raise _UnusableError(f'{folder / name} {why}') from error
    try:
        st = os.fstat(file_fd)
        _check_owner(st, folder / name)
        if not stat.S_ISREG(st.st_mode):
            raise _UnusableError(f'{folder / name} is not a regular file')
        with os.fdopen(file_fd, 'rb', closefd=False) as file:
            return file.read()
    except OSError as error:
        raise _UnusableError(f'{folder / name} is unreadable ({error})') from error
    finally:
        os.close(file_fd)


def _verified(fd, folder, stem):
    """The bytes of <stem>.so if it has the sha256 recorded at its build, else None (warned)."""
    library = f'{stem}.so'
    try:
        data = _read(fd, folder, library)
        if data is None:
            return None
        record = _read(fd, folder, f'{library}.sha256')
        if record is None:
            raise _UnusableError(f'{folder / library} has no recorded sha256 (no '
                                 f'{library}.sha256): an older fjr built it, its build was '
                                 'cut short, or fjr did not build it')
        if record.split()[:1] != [hashlib.sha256(data).hexdigest().encode()]:
            raise _UnusableError(f'{folder / library} does not have the sha256 recorded in '
                                 f'{library}.sha256: damaged, truncated or replaced')
    except _UnusableError as why:
        _log.warning('fjr: %s; building it again', why)
        return None
    return data


def _write_new(fd, name, data):
    """Create file `name` (mode 0600; it must not exist) in folder fd, holding `data`."""
    file_fd = os.open(name, _CREATE, 0o600, dir_fd=fd)
    try:
        with os.fdopen(file_fd, 'wb') as file:
            file.write(data)
    except OSError:
        os.unlink(name, dir_fd=fd)
        raise


def _build(cc, fd, folder, stem, name, source, flags):
    """Compile C text `source` (file `name`.c) with `flags`: <stem>.so, its .sha256, bytes.

    All of it happens in a partial folder: the C text, gcc's temporary files and its output,
    which is renamed into place after its sha256 is recorded.
    """
    library, work = f'{stem}.so', _partial(stem)
    with _writing(folder / work):
        os.mkdir(work, 0o700, dir_fd=fd)
        work_fd = os.open(work, _FOLDER | os.O_NOFOLLOW, dir_fd=fd)
    try:
        with _writing(folder / work / f'{name}.c'):
            _write_new(work_fd, f'{name}.c', source.encode())
        _run_compiler([cc, *flags[:len(FLAGS)], '-o', 'lib.so', f'{name}.c',
                       *flags[len(FLAGS):], '-lm'], work_fd, folder / work)
        with _writing(folder / library):
            built = os.open('lib.so', _READ, dir_fd=work_fd)
            with os.fdopen(built, 'rb') as file:
                os.fchmod(built, 0o600)
                data = file.read()
            record = _partial(f'{library}.sha256')
            _write_new(fd, record, f'{hashlib.sha256(data).hexdigest()}  {library}\n'.encode())
            os.rename(record, f'{library}.sha256', src_dir_fd=fd, dst_dir_fd=fd)
            os.rename('lib.so', library, src_dir_fd=work_fd, dst_dir_fd=fd)
    finally:
        os.close(work_fd)
        shutil.rmtree(work, dir_fd=fd, ignore_errors=True)  # else removed once this process ends
    return data


def _run_compiler(command, work_fd, work):
    """Run `command` in folder work_fd, in a process group that dies with this process.

    `timeout 0` (no time limit) leads the group and passes on the SIGTERM that PR_SET_PDEATHSIG
    sends it when this process dies to the compiler and its children. CacheError if it fails.
    """
    libc = ctypes.CDLL(None, use_errno=True)
    parent = os.getpid()

    def in_child():
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
        if os.getppid() != parent:  # the parent died before prctl
            os._exit(1)
        # A real-time node's compiler runs at the normal priority: at SCHED_FIFO it would hold
        # a core from that node's loop (and every other one) for as long as it compiles.
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        os.fchdir(work_fd)

    timeout = shutil.which('timeout')
    with _writing(work):
        process = subprocess.Popen(
            [timeout, '0', *command] if timeout else command, stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env={**os.environ, 'TMPDIR': '.'},
            preexec_fn=in_child, process_group=0)
    try:
        _, err = process.communicate()
    finally:
        if process.returncode is None:  # an exception, Ctrl-C: the compiler goes too
            _stop(process)
    if process.returncode:
        code = process.returncode
        how = f'killed by {signal.Signals(-code).name}' if code < 0 else f'exit code {code}'
        tail = ' | '.join(err.decode(errors='replace').strip().splitlines()[-3:])
        raise CacheError(f'fjr compile cache: {command[0]} failed ({how}) building in {work}: '
                         f'{tail}. If the disk is full, free space on it or set {CACHE_ENV} to a '
                         'private folder on another one (mkdir -m 700 DIR)')


def _stop(process):
    """End the compiler's process group: SIGTERM, then SIGKILL after STOP_S [s]."""
    for signum in (signal.SIGTERM, signal.SIGKILL):
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.pid, signum)
        try:
            process.wait(STOP_S)
            return
        except subprocess.TimeoutExpired:
            continue


def _loaded_copy(fd, folder, stem, data, load):
    """`load(path, stem)` of a private copy of verified bytes `data`.

    The copy is loaded through the folder's descriptor and unlinked once loaded; its name is
    new in this process, so the loader cannot mistake it for a library it loaded before.
    """
    copy = _partial(f'{stem}.load')
    with _writing(folder / copy):
        _write_new(fd, copy, data)
    try:
        return load(f'/proc/self/fd/{fd}/{copy}', folder / stem)
    finally:
        os.unlink(copy, dir_fd=fd)


def _load(path, stem, f):
    """Casadi.external of the library at `path`, or f if that fails (warned)."""
    try:
        return ca.external(f.name(), path)
    except RuntimeError as error:
        lines = str(error).splitlines()
        why = next((line.split(f'{path}: ', 1)[1] for line in lines
                    if f'Error code: {path}: ' in line), lines[0] if lines else '')
        _warn_once('load', f'fjr: could not load {stem}.so ({why}); trials run in '
                   "CasADi's virtual machine (same results, slower)")
        return f


class BufferedCall:
    """Calls a Function through Function.buffer() on preallocated numpy arrays (no DM copies).

    Inputs are flattened column-major into their buffers; outputs are returned as views shaped
    like the Function's outputs, column vectors as 1-D arrays (copy them before the next call).
    """

    def __init__(self, f):
        self.f = f
        self._buffer, self._trigger = f.buffer()
        self._args = [np.zeros(f.nnz_in(i)) for i in range(f.n_in())]
        self._outs = [np.zeros(f.nnz_out(i)) for i in range(f.n_out())]
        for i, a in enumerate(self._args):
            self._buffer.set_arg(i, memoryview(a))
        for i, o in enumerate(self._outs):
            self._buffer.set_res(i, memoryview(o))
        self._shapes = [(r,) if c == 1 else (r, c)
                        for r, c in (f.size_out(i) for i in range(f.n_out()))]

    def __call__(self, *args):
        """The outputs for `args` (array-likes in the Function's input order)."""
        for dst, a in zip(self._args, args):
            dst[:] = np.asarray(a, dtype=float).reshape(-1, order='F')
        self._trigger()
        return [o.reshape(shape, order='F') for o, shape in zip(self._outs, self._shapes)]
