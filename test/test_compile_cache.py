"""The compile cache (fjr_sim.compiled) loads only what it built, and survives what breaks it.

References: CasADi's virtual machine running the Function itself (every compiled result is
compared with it bit for bit); a planted library whose constructor writes a marker file (loaded,
it would leave the marker); /proc (which processes run); the file system (which files exist,
their owner and mode). Every cache is a tmp_path (FJR_CACHE_DIR) and every Function is small,
so that each test takes seconds.
"""

import errno
import hashlib
import logging
import os
from pathlib import Path
import re
import signal
import stat
import subprocess
import sys
import textwrap
import time
import uuid

import casadi as ca
import numpy as np
import pytest

from fjr_sim import compiled

REPO = Path(__file__).resolve().parent.parent
DEADLINE_S = 60.0  # bound on every wait for a process or a file [s]
NOBODY = 65534  # a uid that is not ours


def small_function():
    """A Function of a few operations, which gcc compiles in a fraction of a second."""
    x = ca.SX.sym('x', 3)
    return ca.Function('fjr_test_cache_safety', [x], [ca.sin(x) * x[0] + ca.exp(-x[2])])


def inputs():
    """Seeded random inputs of small_function."""
    return np.random.default_rng(7).normal(size=(3, 5))


def same_as_vm(built, f):
    """Whether `built` gives f's results (the virtual machine's) bit for bit on inputs()."""
    return all(np.array_equal(np.asarray(built(v)), np.asarray(f(v))) for v in inputs().T)


def library(folder, f):
    """Where the cache keeps f's library."""
    return folder / f'{compiled.cache_key(f)}.so'


def plant_library(path, f, marker):
    """Build at `path` f's real library plus a constructor that writes `marker` when loaded."""
    source = compiled.c_source(f) + textwrap.dedent(f"""
        #include <stdio.h>
        __attribute__((constructor)) static void planted(void) {{
            FILE *out = fopen("{marker}", "w");
            if (out) {{ fputs("planted code ran", out); fclose(out); }}
        }}
        """)
    c_file = path.with_suffix('.c')
    c_file.write_text(source)
    subprocess.run(['gcc', *compiled.FLAGS, '-o', str(path), str(c_file), '-lm'], check=True)
    c_file.unlink()


def python(script, **env):
    """The command and environment of a fresh Python running `script` with fjr and these tests."""
    path = os.pathsep.join(str(p) for p in (REPO, REPO / 'test'))
    return [sys.executable, '-c', script], {**os.environ, 'PYTHONPATH': path, **env}


def wait_for(condition, what):
    """Poll `condition` until it holds; fail naming `what` after DEADLINE_S."""
    deadline = time.monotonic() + DEADLINE_S
    while not condition():
        assert time.monotonic() < deadline, f'timed out waiting for {what}'
        time.sleep(0.02)


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """A private cache folder (FJR_CACHE_DIR), a fresh warning state and the real compiler."""
    folder = tmp_path / 'cache'
    monkeypatch.setenv(compiled.CACHE_ENV, str(folder))
    monkeypatch.delenv('CC', raising=False)
    monkeypatch.setattr(compiled, '_warned', set())
    compiled.compiler.cache_clear()
    yield folder
    compiled.compiler.cache_clear()


def test_the_folder_made_is_private_and_the_hash_recorded(cache):
    """A first build makes the folder 0700, the library 0600 and its sha256sum line."""
    f = small_function()
    assert same_as_vm(compiled.compiled(f), f)
    lib = library(cache, f)
    assert stat.S_IMODE(cache.stat().st_mode) == 0o700
    assert stat.S_IMODE(lib.stat().st_mode) == 0o600
    record = Path(f'{lib}.sha256').read_text()
    assert record == f'{hashlib.sha256(lib.read_bytes()).hexdigest()}  {lib.name}\n'
    assert sorted(p.name for p in cache.iterdir()) == [lib.name, f'{lib.name}.sha256']


@pytest.mark.parametrize('mode', [0o777, 0o775, 0o757])
def test_a_cache_others_can_write_is_refused_naming_it(cache, tmp_path, mode):
    """A planted library in a folder others can write: refused, naming the folder; not loaded."""
    f = small_function()
    cache.mkdir()
    marker = tmp_path / 'marker'
    plant_library(library(cache, f), f, marker)
    cache.chmod(mode)
    refusal = re.escape(f'the folder {cache} is writable by')
    with pytest.raises(compiled.CacheError, match=refusal) as e:
        compiled.compiled(f)
    assert f'chmod go-w {cache}' in str(e.value) and compiled.CACHE_ENV in str(e.value)
    with pytest.raises(compiled.CacheError):
        compiled.check_cache_dir()
    assert not marker.exists()


@pytest.mark.parametrize('how', ['no record', 'swapped', 'symlink'])
def test_a_planted_library_in_a_private_cache_is_not_loaded(cache, tmp_path, caplog, how):
    """A planted library is rebuilt, never loaded.

    Planted with no sha256 recorded, swapped in after a clean build recorded one, or as a
    symbolic link to a library elsewhere.
    """
    f = small_function()
    lib = library(cache, f)
    if how != 'no record':
        compiled.compiled(f)
    cache.mkdir(mode=0o700, exist_ok=True)
    marker = tmp_path / 'marker'
    if how == 'symlink':
        plant_library(tmp_path / 'elsewhere.so', f, marker)
        lib.unlink()
        lib.symlink_to(tmp_path / 'elsewhere.so')
    else:
        plant_library(lib, f, marker)
    built = compiled.compiled(f)
    assert not marker.exists()
    assert same_as_vm(built, f)
    assert {'no record': f'{lib} has no recorded sha256',
            'swapped': f'{lib} does not have the sha256 recorded',
            'symlink': f'{lib} is a symbolic link'}[how] in caplog.text
    assert not lib.is_symlink()
    digest = hashlib.sha256(lib.read_bytes()).hexdigest()  # the rebuilt one, not the planted
    assert Path(f'{lib}.sha256').read_text().split()[0] == digest
    compiled.compiled(f)
    assert not marker.exists()


def test_a_truncated_library_does_not_crash(cache):
    """A library cut to half its size: a fresh process gives the VM's numbers, exit code 0.

    Loaded, a truncated library is SIGBUS (exit code 135 from a shell, -7 here).
    """
    f = small_function()
    compiled.compiled(f)
    lib = library(cache, f)
    data = lib.read_bytes()
    lib.write_bytes(data[:len(data) // 2])
    command, env = python('import sys; from test_compile_cache import same_as_vm, small_function; '
                          'from fjr_sim import compiled; f = small_function(); '
                          'sys.exit(0 if same_as_vm(compiled.compiled(f), f) else 3)')
    done = subprocess.run(command, env=env, capture_output=True, text=True, timeout=DEADLINE_S)
    assert done.returncode == 0, done.stderr
    assert 'does not have the sha256 recorded' in done.stderr
    assert 'Traceback' not in done.stderr
    assert lib.stat().st_size == len(data)


def test_a_garbage_library_is_rebuilt(cache, caplog):
    """Random bytes in place of the library (the old cache gave a traceback): the VM's numbers."""
    f = small_function()
    compiled.compiled(f)
    lib = library(cache, f)
    lib.write_bytes(np.random.default_rng(3).bytes(lib.stat().st_size))
    assert same_as_vm(compiled.compiled(f), f)
    assert 'damaged, truncated or replaced' in caplog.text


@pytest.mark.skipif(os.geteuid() != 0, reason='giving a file to another uid needs root')
@pytest.mark.parametrize('which', ['.so', '.so.sha256', 'folder'])
def test_a_file_of_another_user_is_refused_naming_it(cache, which):
    """The library, its sha256 or the folder owned by uid 65534: refused, naming it."""
    f = small_function()
    compiled.compiled(f)
    path = cache if which == 'folder' else cache / f'{compiled.cache_key(f)}{which}'
    os.chown(path, NOBODY, NOBODY)
    with pytest.raises(compiled.CacheError, match=re.escape(f'{path} belongs to uid {NOBODY}')):
        compiled.compiled(f)


def test_a_file_others_can_write_is_refused_naming_it(cache):
    """A group-writable library: refused, naming it and how to fix it."""
    f = small_function()
    compiled.compiled(f)
    lib = library(cache, f)
    lib.chmod(0o664)
    refusal = re.escape(f'{lib} is writable by group')
    with pytest.raises(compiled.CacheError, match=refusal) as e:
        compiled.compiled(f)
    assert f'rm {lib}' in str(e.value)


def tagged_processes(tag):
    """Pids of the processes (not zombies, not this one) with FJR_TEST_TAG=`tag`."""
    found = []
    for entry in Path('/proc').iterdir():
        if entry.name.isdigit() and int(entry.name) != os.getpid():
            try:
                if f'FJR_TEST_TAG={tag}\0'.encode() in (entry / 'environ').read_bytes():
                    found.append(int(entry.name))
            except OSError:  # ended meanwhile, or not ours to read
                continue
    return found


def slow_compiler(folder):
    """A CC that says it started (file 'started'), then sleeps in a child before running gcc."""
    cc = folder / 'slow-cc'
    cc.write_text(textwrap.dedent(f"""\
        #!/bin/sh
        case "$1" in --version) exec gcc --version;; esac
        touch {folder}/started
        if [ -n "$FJR_TEST_SIGNAL_PID" ]; then kill -USR1 "$FJR_TEST_SIGNAL_PID"; fi
        sleep 600
        exec gcc "$@"
        """))
    cc.chmod(0o755)
    return cc


def partials(folder):
    """Names of the partial files and folders in the cache."""
    return sorted(p.name for p in folder.iterdir() if p.name.endswith('.partial'))


def test_a_killed_first_compile_leaves_no_compiler_and_no_partial(cache, tmp_path, caplog):
    """SIGKILL during a compile: the compiler and its child end; the next build cleans up.

    The next build removes the dead process's partial, and keeps a live process's and another
    host's.
    """
    tag = uuid.uuid4().hex
    command, env = python('from test_compile_cache import small_function; '
                          'from fjr_sim import compiled; compiled.compiled(small_function())',
                          CC=str(slow_compiler(tmp_path)), FJR_TEST_TAG=tag)
    fjr = subprocess.Popen(command, env=env)
    live = subprocess.Popen(['sleep', '600'])
    try:
        wait_for((tmp_path / 'started').exists, 'the compiler to start')
        assert len(tagged_processes(tag)) >= 3  # fjr, timeout, the sh of slow-cc, its sleep
        dead = partials(cache)
        assert len(dead) == 1 and f'.{fjr.pid}@' in dead[0]
        fjr.kill()
        fjr.wait(DEADLINE_S)
        wait_for(lambda: not tagged_processes(tag), 'the compiler to end')
        kept = [f'x.0.{live.pid}@{compiled._host()}.partial',
                f'x.0.{fjr.pid}@another-host.partial']
        for name in kept:
            (cache / name).write_text('')
        f = small_function()
        with caplog.at_level(logging.INFO, logger=compiled.__name__):
            assert same_as_vm(compiled.compiled(f), f)
        assert partials(cache) == sorted(kept)
        assert f'removed {cache / dead[0]}, left by process {fjr.pid}' in caplog.text
    finally:
        for process in (fjr, live):
            process.kill()
            process.wait(DEADLINE_S)


def test_an_interrupted_compile_ends_the_compiler(cache, tmp_path, monkeypatch):
    """An exception during a compile ends the compiler and its child, and removes the partial.

    The exception comes from a signal handler, as Ctrl-C's KeyboardInterrupt does.
    """
    tag = uuid.uuid4().hex
    monkeypatch.setenv('FJR_TEST_TAG', tag)
    monkeypatch.setenv('FJR_TEST_SIGNAL_PID', str(os.getpid()))
    monkeypatch.setenv('CC', str(slow_compiler(tmp_path)))
    compiled.compiler.cache_clear()

    class SignalledError(Exception):
        pass

    def interrupt(signum, frame):
        raise SignalledError

    previous = signal.signal(signal.SIGUSR1, interrupt)
    try:
        with pytest.raises(SignalledError):
            compiled.compiled(small_function())
    finally:
        signal.signal(signal.SIGUSR1, previous)
    assert (tmp_path / 'started').exists()
    wait_for(lambda: not tagged_processes(tag), 'the compiler to end')
    assert partials(cache) == []


@pytest.mark.parametrize('when', ['building', 'loading'])
def test_a_full_disk_names_the_path(cache, monkeypatch, when):
    """ENOSPC writing into the cache: a CacheError naming the file and what to do.

    The write that fails is the C text (building) or the private copy that is loaded (loading).
    """
    f = small_function()
    if when == 'loading':
        compiled.compiled(f)

    def full_disk(fd, name, data):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(compiled, '_write_new', full_disk)
    with pytest.raises(compiled.CacheError, match='No space left on device') as e:
        compiled.compiled(f)
    assert f'cannot write {cache}{os.sep}fjr_test_cache_safety_' in str(e.value)
    assert 'free space on that disk' in str(e.value) and compiled.CACHE_ENV in str(e.value)
    assert partials(cache) == []


def test_a_compiler_that_fails_for_lack_of_space_names_the_folder(cache, tmp_path, monkeypatch):
    """Gcc failing as on a full disk: a CacheError with its message and the build folder."""
    cc = tmp_path / 'full-cc'
    cc.write_text('#!/bin/sh\ncase "$1" in --version) exec gcc --version;; esac\n'
                  'echo "ld: final link failed: No space left on device" >&2\nexit 1\n')
    cc.chmod(0o755)
    monkeypatch.setenv('CC', str(cc))
    compiled.compiler.cache_clear()
    with pytest.raises(compiled.CacheError, match='No space left on device') as e:
        compiled.compiled(small_function())
    assert f'building in {cache}{os.sep}fjr_test_cache_safety_' in str(e.value)
    assert 'exit code 1' in str(e.value) and 'free space' in str(e.value)
    assert partials(cache) == []


def test_a_library_the_loader_refuses_runs_in_the_virtual_machine(cache, monkeypatch, caplog):
    """Casadi.external failing (e.g. a noexec mount): f itself, with one warning in all."""
    f = small_function()

    def refuse(name, path):
        raise RuntimeError(f'Error code: {path}: failed to map segment from shared object')

    monkeypatch.setattr(compiled.ca, 'external', refuse)
    assert compiled.compiled(f) is f
    assert compiled.compiled(f) is f
    assert caplog.text.count('failed to map segment') == 1
    assert "CasADi's virtual machine" in caplog.text
    assert partials(cache) == []


@pytest.mark.parametrize('command', [
    ['fjr_controller.trial', '--payload', '1.0'],
    ['fjr_dlcc.study', '--out', 'OUT', '--workers', '2', '--no-progress'],
])
def test_the_command_lines_refuse_an_unsafe_cache_with_exit_code_2(cache, tmp_path, command):
    """A world-writable cache: exit code 2 and the one-line error, no traceback, no output."""
    cache.mkdir()
    cache.chmod(0o777)
    out = tmp_path / 'out'
    args = ['-m', *[str(out) if a == 'OUT' else a for a in command], '--config',
            str(REPO / 'config' / 'paper.yaml')]
    env = {**os.environ, 'PYTHONPATH': str(REPO), compiled.CACHE_ENV: str(cache)}
    done = subprocess.run([sys.executable, *args], env=env, capture_output=True, text=True,
                          timeout=DEADLINE_S)
    assert done.returncode == 2, done.stderr
    assert f'error: fjr compile cache: the folder {cache} is writable' in done.stderr
    assert 'Traceback' not in done.stderr and not out.exists()


def test_a_real_time_process_compiles_at_the_normal_priority(tmp_path):
    """The compiler of a SCHED_FIFO process runs under SCHED_OTHER (it would hold a core).

    Reference: the kernel's own policy of the compiler process, which a wrapper named by CC
    writes down (os.sched_getscheduler) before it runs gcc; c_library of a one-line C file is
    built from a SCHED_FIFO process, and loaded and called to show it was built.
    """
    try:
        probe = subprocess.run(['chrt', '-f', '1', 'true'], capture_output=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        pytest.skip('chrt not available')
    if probe.returncode != 0:
        pytest.skip('SCHED_FIFO is not allowed here')
    policy = tmp_path / 'policy'
    wrapper = tmp_path / 'cc'
    wrapper.write_text(textwrap.dedent(f"""\
        #!{sys.executable}
        import os, sys
        with open({str(policy)!r}, 'a') as out:
            out.write(f'{{os.sched_getscheduler(0)}} {{" ".join(sys.argv[1:])}}' + chr(10))
        os.execvp('gcc', ['gcc', *sys.argv[1:]])
    """))
    wrapper.chmod(0o700)
    script = textwrap.dedent("""
        import os
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
        from fjr_sim.compiled import c_library
        lib = c_library('fjr_test_policy', 'int fjr_test_seven(void) { return 7; }\\n', ())
        assert lib.fjr_test_seven() == 7
    """)
    env = {**os.environ, 'CC': str(wrapper), compiled.CACHE_ENV: str(tmp_path / 'cache'),
           'PYTHONPATH': str(REPO)}
    done = subprocess.run(['chrt', '-o', '0', sys.executable, '-c', script], env=env,
                          capture_output=True, text=True, timeout=DEADLINE_S)
    assert done.returncode == 0, done.stderr
    builds = [line.split()[0] for line in policy.read_text().splitlines() if '-shared' in line]
    assert builds == [str(os.SCHED_OTHER)], policy.read_text()
