"""Output files: checked before a run starts, written atomically.

``check_output_path`` says before any work whether a file can be created where the user asked
(the directory exists and accepts a new file, the suffix is one the writer knows), so a long run
never ends in a traceback about its output. ``atomic_write`` writes a temporary file beside the
target, flushes it to disk and renames it over the target: a reader (or a restarted sweep) sees
the old file or the complete new one, never a truncated one, even when the disk fills up or the
process is killed. New files get the usual permissions (0666 minus the umask).
"""
from __future__ import annotations

import os
import secrets
from pathlib import Path

__all__ = ["check_output_path", "atomic_write", "plot_suffixes"]


def _temporary_beside(path: Path) -> Path:
    return path.with_name(f".{path.name}.{secrets.token_hex(6)}.tmp")


def atomic_write(path, write) -> None:
    """write(binary file) into a temporary file beside ``path``, fsync, then os.replace over it.
    On any error the temporary file is removed and ``path`` is left as it was."""
    path = Path(path)
    tmp = _temporary_beside(path)
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)  # the umask applies
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def plot_suffixes() -> tuple:
    """The file suffixes matplotlib can write (empty without matplotlib)."""
    try:
        from matplotlib.backend_bases import FigureCanvasBase
    except ImportError:
        return ()
    return tuple(sorted(FigureCanvasBase.get_supported_filetypes()))


def check_output_path(path, what: str, suffixes=None, directory: bool = False) -> Path:
    """ValueError unless ``path`` can be written: its suffix (without the dot, lower case) is one
    of ``suffixes`` (if given), it is not a directory (or is one, with ``directory``), and its
    directory exists and accepts a new file (tried, so read-only file systems and /proc count).
    Nothing is left behind."""
    p = Path(os.path.expanduser(str(path)))
    if not str(path):
        raise ValueError(f"{what}: the path is empty")
    if not directory and p.is_dir():
        raise ValueError(f"{what} {str(path)!r} is a directory")
    if suffixes is not None and not directory:
        suffix = p.suffix.lower().lstrip(".")
        if suffix not in suffixes:
            names = [f".{s}" for s in suffixes]
            choices = " or ".join(names) if len(names) <= 2 else "one of " + ", ".join(names)
            raise ValueError(f"{what} {str(path)!r} must end in {choices}")
    if directory:
        if p.exists() and not p.is_dir():
            raise ValueError(f"{what} {str(path)!r} exists and is not a directory")
        probe_dir = p if p.is_dir() else next((a for a in p.parents if a.exists()), Path("."))
    else:
        if p.exists() and not os.access(p, os.W_OK):
            raise ValueError(f"{what} {str(path)!r} is read-only")
        probe_dir = p.parent
        if not probe_dir.is_dir():
            raise ValueError(f"{what} {str(path)!r}: directory {str(probe_dir)!r} does not exist")
    if not probe_dir.is_dir():
        raise ValueError(f"{what} {str(path)!r}: {str(probe_dir)!r} is not a directory")
    probe = _temporary_beside(probe_dir / "probe")
    try:
        fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except OSError as exc:
        raise ValueError(f"{what} {str(path)!r} cannot be written: {exc.strerror or exc} "
                         f"(in {str(probe_dir)!r})") from None
    os.close(fd)
    os.unlink(probe)
    return p
