"""Build tf2_msgs (vendor/tf2_msgs) into the venv that holds fjr's pinned ROS wheels.

    python tools/build_tf2_msgs.py        # run with the venv's python; run.sh does, once

The ROS wheels stop at geometry_msgs: rclpy has no /tf message type until tf2_msgs is built
from its definitions with the rosidl generator wheels (requirements.txt pins them) and colcon,
installed into the venv itself (--merge-install): its Python package lands in the venv's
site-packages, its libraries in <venv>/lib (which the wheels' bootstrapper puts on
LD_LIBRARY_PATH) and its ament index entry beside the wheels' own. Nothing else is needed at
run time.

Before that, the wheels' exported CMake targets are made to name this interpreter's headers.
Each `<pkg>__rosidl_generator_pyExport.cmake` carries the include directories of the machine
that built the wheels (Python and numpy under /opt/python/cp311-cp311/...), and CMake refuses
an imported target whose include directory does not exist. They are rewritten to this
interpreter's Python and numpy include directories: the headers the generated extension is
compiled against must be those of the Python that loads it, so a symlink to a path that
merely exists (/opt/python, root only, outside the venv) would be the wrong fix. Rewriting is
idempotent: once they exist, the paths are left as they are.
"""

from pathlib import Path
import re
import shutil
import subprocess
import sys
import sysconfig
import tempfile

REPO = Path(__file__).resolve().parent.parent
PACKAGE = REPO / 'vendor' / 'tf2_msgs'
EXPORTS = 'share/*/cmake/*__rosidl_generator_pyExport.cmake'
INCLUDES = re.compile(r'(INTERFACE_INCLUDE_DIRECTORIES ")([^"]*)(")')
BUILD_TIMEOUT_S = 900


class BuildError(RuntimeError):
    """tf2_msgs could not be built; the message says what is missing."""


def local_include(path, python_include, numpy_include):
    """The local counterpart of include directory `path` of the wheels' builder."""
    if Path(path).exists():
        return path
    if re.search(r'/include/python3\.\d+$', path):
        return python_include
    if path.endswith('/numpy/_core/include'):
        return numpy_include
    raise BuildError(f'an exported include directory {path!r} does not exist and is neither '
                     "Python's nor numpy's: fix it by hand or reinstall requirements.txt")


def fix_exported_includes(prefix, python_include, numpy_include):
    """Rewrite the wheels' pyExport CMake files under `prefix` to local includes; files changed."""
    changed = []
    for path in sorted(Path(prefix).glob(EXPORTS)):
        text = path.read_text(encoding='utf-8')

        def local(match):
            dirs = [local_include(d, python_include, numpy_include)
                    for d in match.group(2).split(';') if d]
            return match.group(1) + ';'.join(dirs) + match.group(3)

        fixed = INCLUDES.sub(local, text)
        if fixed != text:
            path.write_text(fixed, encoding='utf-8')
            changed.append(path)
    return changed


def include_dirs():
    """(Python, numpy) include directories of this interpreter; BuildError if Python.h lacks."""
    import numpy

    python_include = sysconfig.get_path('include')
    if not (Path(python_include) / 'Python.h').exists():
        raise BuildError(f'no Python.h in {python_include}: install the Python headers '
                         '(Debian: apt-get install python3-dev)')
    return python_include, numpy.get_include()


def build(prefix):
    """Colcon-build vendor/tf2_msgs into `prefix` (the venv), merged, without its tests."""
    for tool in ('cmake', 'c++'):
        if shutil.which(tool) is None:
            raise BuildError(f'{tool} is not on PATH: tf2_msgs is built with CMake and a C++ '
                             'compiler (Debian: apt-get install cmake g++)')
    colcon = Path(prefix) / 'bin' / 'colcon'
    with tempfile.TemporaryDirectory(prefix='fjr_tf2_msgs_') as work:
        command = [str(colcon), '--log-base', f'{work}/log', 'build', '--paths', str(PACKAGE),
                   '--build-base', f'{work}/build', '--install-base', str(prefix),
                   '--merge-install', '--event-handlers', 'console_direct-',
                   '--cmake-args', '-DBUILD_TESTING=OFF', f'-DPython3_EXECUTABLE={sys.executable}']
        result = subprocess.run(command, cwd=work, capture_output=True, text=True,
                                timeout=BUILD_TIMEOUT_S)
    if result.returncode != 0:
        raise BuildError(f'colcon build of {PACKAGE} failed ({result.returncode}):\n'
                         f'{result.stdout[-4000:]}\n{result.stderr[-4000:]}')


def check_import():
    """Import tf2_msgs' TFMessage in a fresh interpreter of the venv (its libraries loaded)."""
    result = subprocess.run([sys.executable, '-c', 'from tf2_msgs.msg import TFMessage; '
                             'TFMessage()'], capture_output=True, text=True, timeout=120)
    if result.returncode != 0:
        raise BuildError(f'tf2_msgs was built but does not import:\n{result.stderr}')


def main():
    """Fix the exported includes, build, check; exit 1 with the reason if anything fails."""
    prefix = sys.prefix
    try:
        fix_exported_includes(prefix, *include_dirs())
        build(prefix)
        check_import()
    except BuildError as error:
        print(f'build_tf2_msgs: {error}', file=sys.stderr)
        sys.exit(1)


if __name__ == '__main__':
    main()
