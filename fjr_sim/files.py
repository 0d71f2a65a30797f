"""Output files written whole or not at all: a temporary file beside the target, then a rename.

A kill at any instant leaves either the previous file or the new one, never a half-written one,
and at most one temporary file (named `.<name>.partial-<pid>`), which `remove_partials` clears.
"""

import os
from pathlib import Path

PARTIAL = '.partial-'


def partial_path(path):
    """The temporary name a file or folder is written under before it is renamed to `path`."""
    path = Path(path)
    return path.with_name(f'.{path.name}{PARTIAL}{os.getpid()}')


def is_partial(path):
    """Whether `path` is a temporary file or folder of fjr's naming."""
    name = Path(path).name
    return name.startswith('.') and PARTIAL in name


def replace_from_partial(partial, path):
    """Rename the finished `partial` to `path` (atomic on one filesystem)."""
    os.replace(partial, path)


def write_text(path, text):
    """Write `text` (UTF-8) to `path` atomically."""
    tmp = partial_path(path)
    try:
        tmp.write_text(text, encoding='utf-8')
        replace_from_partial(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_bytes_with(path, write):
    """Call `write(file)` on a binary file that becomes `path` atomically once it returns."""
    tmp = partial_path(path)
    try:
        with open(tmp, 'wb') as f:
            write(f)
        replace_from_partial(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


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


def remove_partials(folder):
    """Delete the temporary files and folders that interrupted writes left in `folder` (tree)."""
    import shutil

    folder = Path(folder)
    if not folder.is_dir():
        return []
    removed = []
    for path in sorted(folder.rglob(f'.*{PARTIAL}*')):
        if not is_partial(path) or not path.exists():
            continue
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        else:
            path.unlink()
        removed.append(path)
    return removed
