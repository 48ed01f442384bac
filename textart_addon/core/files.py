"""Files in and out, safely: inputs are read only from regular files and within a size limit;
no output may name an input or another output; a set of outputs is committed all or nothing.

Used by the batch CLI, the Blender exporters and the frame farm, so that bad input can never
cost data: a failed run leaves every existing file as it was.
"""
from __future__ import annotations

import os
import stat
import tempfile

from .errors import InputError, OutputError

#: default size limits of inputs in MiB (``--max-input-mb`` raises them)
DEFAULT_LIMITS_MB = {"text": 16, "font": 64, "scene": 4096, "mesh": 4096}


def _describe(mode):
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def check_input_file(path, what, limit_mb=None):
    """Raise :class:`InputError` unless ``path`` is an existing, readable regular file of at
    most ``limit_mb`` MiB.  ``what`` names the flag in the message (``'--font'``).  Returns the
    path as a string."""
    p = os.fspath(path)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise InputError(f"{what} {p} does not exist.") from None
    except OSError as e:
        raise InputError(f"{what} {p}: cannot read it ({e.strerror or e}).") from None
    if not stat.S_ISREG(st.st_mode):
        raise InputError(f"{what} {p} is {_describe(st.st_mode)}, not a file.")
    if not os.access(p, os.R_OK):
        raise InputError(f"{what} {p}: permission denied.")
    if limit_mb is not None and st.st_size > limit_mb * 1024 * 1024:
        raise InputError(f"{what} {p} is {st.st_size / 2**20:.0f} MiB, over the {limit_mb:g} MiB "
                         f"limit (raise it with --max-input-mb).")
    return p


def read_text_file(path, what="--text-file", limit_mb=DEFAULT_LIMITS_MB["text"]):
    """The UTF-8 text of a regular file of at most ``limit_mb`` MiB (:class:`InputError`
    otherwise: a directory, FIFO or device, too large, not UTF-8)."""
    p = check_input_file(path, what, limit_mb)
    limit = int(limit_mb * 1024 * 1024)
    try:
        with open(p, "rb") as f:
            data = f.read(limit + 1)        # the file may grow after the check
    except OSError as e:
        raise InputError(f"cannot read {what} {p}: {e.strerror or e}.") from None
    if len(data) > limit:
        raise InputError(f"{what} {p} is over the {limit_mb:g} MiB limit (raise it with --max-input-mb).")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError(f"{what} {p} is not UTF-8 text.") from None


def _key(path):
    try:
        st = os.stat(path)
        return ("inode", st.st_dev, st.st_ino) if stat.S_ISREG(st.st_mode) else ("path", os.path.realpath(path))
    except OSError:
        return ("path", os.path.realpath(path))


def check_no_clobber(outputs, inputs):
    """Refuse outputs that name an input file or another output.

    ``outputs`` / ``inputs``: ``{flag: path or None}``.  Paths are compared by file identity
    (hard links and symlinks included) and by real path.  Devices (``/dev/null``, ``/dev/stdout``)
    may be named by several outputs."""
    seen = {}
    for flag, p in inputs.items():
        if p:
            seen[_key(p)] = ("input", flag, p)
    for flag, p in outputs.items():
        if not p:
            continue
        k = _key(p)
        if k in seen:
            kind, other, op = seen[k]
            if kind == "input":
                raise InputError(f"{flag} {p} is the input file of {other}; writing it would "
                                 f"destroy the input. Give the output another path.")
            if not is_special(p):
                raise InputError(f"{other} and {flag} name the same file {p}; give each output "
                                 f"its own path.")
        seen[k] = ("output", flag, p)


def is_special(path):
    """True when ``path`` exists and is not a regular file (a device such as /dev/stdout or
    /dev/null, a FIFO): it must be written into, never replaced by a renamed temporary file."""
    try:
        return os.path.exists(path) and not os.path.isfile(path)
    except (OSError, ValueError):
        return False


def _umask_mode():
    m = os.umask(0)
    os.umask(m)
    return 0o666 & ~m


def _copy_into(tmp, path):
    import shutil
    with open(tmp, "rb") as src, open(path, "wb") as dst:
        shutil.copyfileobj(src, dst)


def _backup(path):
    """A hard link (or copy) of the existing regular file ``path`` beside it, or None."""
    if not os.path.isfile(path):
        return None
    bak = tempfile.mktemp(prefix=".textart-bak-", dir=os.path.dirname(os.path.abspath(path)))
    try:
        os.link(path, bak)
    except OSError:
        import shutil
        shutil.copy2(path, bak)
    return bak


def commit_all(temps):
    """Move every finished temporary file of ``temps`` (``[(tmp, path)]``) into place, all or
    nothing: special targets (devices, FIFOs — the ones that can fail while being written) are
    written first; then regular files are renamed, each existing target kept as a hard-linked
    backup until the whole set is in place, so a failure restores every target as it was.
    Raises :class:`OutputError`; ``temps`` is emptied on success."""
    mode = _umask_mode()
    special = [(t, p) for t, p in temps if is_special(p)]
    regular = [(t, p) for t, p in temps if not is_special(p)]
    try:
        for tmp, path in special:
            _copy_into(tmp, path)
    except OSError as e:
        raise OutputError(f"cannot write {path}: {e.strerror or e}.") from None
    done, backups = [], {}
    try:
        for tmp, path in regular:
            try:
                os.chmod(tmp, mode)
            except OSError:
                pass
            backups[path] = _backup(path)
            os.replace(tmp, path)
            done.append(path)
    except OSError as e:
        for path in reversed(done):
            bak = backups.get(path)
            try:
                if bak:
                    os.replace(bak, path)
                else:
                    os.unlink(path)
            except OSError:
                pass
        raise OutputError(f"cannot write {path}: {e.strerror or e}; no output was changed.") from None
    finally:
        unlink_quietly(b for b in backups.values() if b)
    unlink_quietly(tmp for tmp, _ in special)
    temps.clear()


def unlink_quietly(paths):
    """Remove each of ``paths`` that exists; errors are ignored (clean-up after a failure)."""
    for p in paths:
        try:
            os.unlink(p)
        except OSError:
            pass


__all__ = ["DEFAULT_LIMITS_MB", "check_input_file", "read_text_file", "check_no_clobber",
           "is_special", "commit_all", "unlink_quietly"]
