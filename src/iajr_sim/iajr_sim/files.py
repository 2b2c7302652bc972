"""File helpers shared by the packages (no ROS): atomic writes.

Parameter files, identification results, calibration points and recording manifests are
written so that an interrupted write (Ctrl-C, SIGTERM, power loss) leaves the previous file or
none -- never a partial one.
"""

from __future__ import annotations

import os
import tempfile

__all__ = ['atomic_write_text']


def atomic_write_text(path, text: str) -> str:
    """Write ``text`` to ``path`` atomically: a temporary file in the same folder, flushed and
    fsynced, then ``os.replace``d over ``path``. Creates missing folders, keeps an existing
    file's permission bits (a new file gets the usual umask-based mode), removes the temporary
    file on any failure or interruption. Returns the absolute path."""
    path = os.path.abspath(os.path.expanduser(os.fspath(path)))
    directory = os.path.dirname(path)
    os.makedirs(directory, exist_ok=True)
    try:
        mode = os.stat(path).st_mode & 0o7777
    except FileNotFoundError:
        umask = os.umask(0)
        os.umask(umask)
        mode = 0o666 & ~umask
    fd, tmp = tempfile.mkstemp(prefix='.' + os.path.basename(path) + '.', suffix='.tmp',
                               dir=directory)
    try:
        with os.fdopen(fd, 'w', encoding='utf-8', newline='') as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path
