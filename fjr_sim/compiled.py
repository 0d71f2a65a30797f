"""CasADi Functions compiled to C with the system compiler, cached on disk, called on numpy memory.

`compiled(f)` writes f's C with CasADi's code generator, builds a shared library with
`gcc -O1` and loads it with casadi.external. The library is cached under a hash of everything
that decides the binary (the C text, compiler version, flags, CasADi version, machine), so a
process, a Dask worker or a node loads it in milliseconds; it is built in a temporary file and
renamed, so concurrent builders are safe. Without a C compiler the Function runs in CasADi's
virtual machine, which gives the same numbers, only slower (docs/design.md §3).

-O1 and no -march: -march=native enables fused multiply-add, which changes results in the last
bits; -O0 … -O3 without it agree bit for bit with each other and with the virtual machine.
"""

import functools
import hashlib
import os
from pathlib import Path
import platform
import shutil
import subprocess
import sys
import tempfile

import casadi as ca
import numpy as np

FLAGS = ('-O1', '-fPIC', '-shared')
CACHE_ENV = 'FJR_CACHE_DIR'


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


def _key(source, version):
    """The cache key of C text `source` built by the compiler of `version` (24 hex digits)."""
    h = hashlib.sha256()
    for part in (source, version, ' '.join(FLAGS), ca.__version__, platform.machine()):
        h.update(part.encode())
        h.update(b'\0')
    return h.hexdigest()[:24]


_warned = []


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
    """F compiled and loaded (cached), or f itself in the virtual machine without a compiler."""
    found = compiler()
    if found is None:
        if not _warned:
            _warned.append(True)
            print("fjr: no C compiler (gcc) found; trials run in CasADi's virtual machine "
                  '(same results, slower). On Debian: apt-get install gcc', file=sys.stderr)
        return f
    cc = found[0]
    folder = cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        c_file = Path(tmp) / f'{f.name()}.c'
        c_file.write_text(c_source(f))
        library = folder / f'{cache_key(f, c_file.read_text())}.so'
        if not library.exists():
            fd, partial = tempfile.mkstemp(suffix='.so.partial', dir=folder)
            os.close(fd)
            try:
                subprocess.run([cc, *FLAGS, '-o', partial, str(c_file), '-lm'], check=True,
                               capture_output=True)
                os.replace(partial, library)
            finally:
                if os.path.exists(partial):
                    os.unlink(partial)
    return ca.external(f.name(), str(library))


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
