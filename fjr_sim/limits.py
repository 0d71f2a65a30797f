"""The bounds on input size and work that fjr refuses to go beyond, each stated once.

An input beyond a bound is refused before any work, with an error naming the input (file or
key), its value and the bound. The sample bound is the default of `path.max_samples`, which a
config may raise; the file sizes are fixed.
"""

import os
from pathlib import Path
import stat

# A parameters file (config/paper.yaml: 2.8 kB): 1 MiB is hundreds of times any real one [B].
MAX_CONFIG_BYTES = 1 << 20
# A robot description (config/puma560.urdf: 4.1 kB; URDFs with inline meshes can reach a few
# MiB) [B].
MAX_URDF_BYTES = 16 << 20
# Control samples of one trial, path.duration × controller.rate_hz (path.max_samples' default):
# 10⁴ s at 1 kHz. A trial keeps its reference, states, commands and their evaluation: for the
# paper's two-joint arm 10⁷ samples take 86 s and 5.6 GB (bench/path_checks.py --trial) [-].
MAX_SAMPLES = 10_000_000


class InputFileError(ValueError):
    """An input file is not a regular file, too large, or not UTF-8 text."""


def read_bounded_text(path, max_bytes, what):
    """The UTF-8 text of the regular file `path` (a `what`, e.g. 'robot description').

    Refused (InputFileError naming the path and the bound) before reading if the file is not a
    regular file (a device such as /dev/zero, a FIFO, a folder) or holds more than `max_bytes`;
    at most max_bytes + 1 bytes are ever read (a file that grows, a /proc file of size 0).
    OSError if it cannot be opened.
    """
    path = Path(path)
    status = os.stat(path)
    if not stat.S_ISREG(status.st_mode):
        raise InputFileError(f'{path}: not a regular file (a device, FIFO or folder); a {what} '
                             'must be a file')
    if status.st_size > max_bytes:
        raise InputFileError(f'{path}: {status.st_size} bytes, more than the {max_bytes} bytes '
                             f'({_mib(max_bytes)}) a {what} may have')
    with open(path, 'rb') as stream:
        data = stream.read(max_bytes + 1)
    if len(data) > max_bytes:
        raise InputFileError(f'{path}: more than the {max_bytes} bytes ({_mib(max_bytes)}) a '
                             f'{what} may have')
    try:
        return data.decode('utf-8')
    except UnicodeDecodeError as error:
        raise InputFileError(f'{path}: not UTF-8 text at byte {error.start}; a {what} is '
                             'UTF-8 text') from None


def _mib(size):
    return f'{size / (1 << 20):g} MiB'
