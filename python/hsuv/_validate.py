"""Checks of user input shared by the Python facades: each raises TypeError (wrong type) or
ValueError (out of bounds) naming the field, the expected type or bound and the value.

Booleans are accepted only where a boolean is expected (``True`` is not the number 1 here, and
``"no"`` is not ``True``); sizes that decide how much memory or time a call takes are checked
before any work starts (``check_memory``).
"""
from __future__ import annotations

import math
import numbers
import os

import numpy as np

__all__ = ["InputTypeError", "number", "integer", "boolean", "vector", "state", "choice", "check_memory", "memory_limit", "shown",
           "MAX_THREADS"]

class InputTypeError(TypeError, ValueError):
    """A value of the wrong type. A TypeError, and a ValueError too, so code that catches the
    ValueError of bad input (the CLI, scripts written before) sees it as well."""


MAX_THREADS = 4096
"""The largest thread count accepted anywhere (the C++ side uses at most the cores it has)."""


def shown(value) -> str:
    """How a rejected value appears in a message: its repr (shortened) and its type."""
    text = repr(value)
    if len(text) > 80:
        text = text[:77] + "..."
    return f"{text} ({type(value).__name__})"


def _is_bool(value) -> bool:
    return isinstance(value, (bool, np.bool_))


def number(value, field: str, *, lo=None, hi=None, lo_open: bool = False, hi_open: bool = False,
           finite: bool = True) -> float:
    """A real number as float: TypeError for anything else (booleans and strings included),
    ValueError if it is NaN, infinite while ``finite``, or outside [lo, hi] (open ends with
    lo_open / hi_open)."""
    if _is_bool(value) or isinstance(value, (str, bytes)) or not isinstance(value, numbers.Real):
        if isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf":
            value = value.item()
        else:
            raise InputTypeError(f"{field} must be a number, got {shown(value)}")
    try:
        v = float(value)
    except OverflowError:
        raise ValueError(f"{field} must be a finite number, got {shown(value)}") from None
    if math.isnan(v):
        raise ValueError(f"{field} must not be NaN")
    if finite and math.isinf(v):
        raise ValueError(f"{field} must be finite, got {v!r}")
    if lo is not None and (v < lo or (lo_open and v == lo)):
        raise ValueError(f"{field} must be {'>' if lo_open else '>='} {lo!r}, got {v!r}")
    if hi is not None and (v > hi or (hi_open and v == hi)):
        raise ValueError(f"{field} must be {'<' if hi_open else '<='} {hi!r}, got {v!r}")
    return v


def integer(value, field: str, *, lo=None, hi=None) -> int:
    """An integer as int: integral floats (1e6, from TOML or JSON) are accepted, 1.5, NaN, inf,
    booleans and strings are not; ValueError outside [lo, hi]."""
    if _is_bool(value) or isinstance(value, (str, bytes)):
        raise InputTypeError(f"{field} must be an integer, got {shown(value)}")
    if isinstance(value, numbers.Integral):
        v = int(value)
    elif isinstance(value, numbers.Real):
        f = float(value)
        if not math.isfinite(f) or f != math.floor(f):
            raise ValueError(f"{field} must be a whole number, got {shown(value)}")
        v = int(f)
    else:
        raise InputTypeError(f"{field} must be an integer, got {shown(value)}")
    if lo is not None and v < lo:
        raise ValueError(f"{field} must be >= {lo}, got {v}")
    if hi is not None and v > hi:
        raise ValueError(f"{field} must be <= {hi}, got {v}")
    return v


def boolean(value, field: str) -> bool:
    """True or False only (also NumPy booleans): TypeError for 1, "no", None ..."""
    if not _is_bool(value):
        raise InputTypeError(f"{field} must be True or False, got {shown(value)}")
    return bool(value)


def vector(value, field: str, size: int | None = None, finite: bool = True) -> np.ndarray:
    """A 1-D float64 array of numbers (no booleans, no strings; NaN and inf refused while
    ``finite``); ValueError unless it has exactly ``size`` entries."""
    if isinstance(value, (str, bytes)) or np.isscalar(value) or value is None:
        raise InputTypeError(f"{field} must be a sequence of numbers, got {shown(value)}")
    if isinstance(value, (list, tuple)) and any(_is_bool(x) for x in value):
        raise InputTypeError(f"{field} must be a sequence of numbers (not booleans), got {shown(value)}")
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError):  # ragged nesting
        raise InputTypeError(f"{field} must be a sequence of numbers, got {shown(value)}") from None
    if arr.dtype.kind == "O":
        for x in arr.ravel():
            number(x, f"{field}[]", finite=False)
    elif arr.dtype.kind not in "iuf":
        raise InputTypeError(f"{field} must be a sequence of numbers, got {shown(value)}")
    if arr.ndim != 1:
        raise ValueError(f"{field} must be a 1-D sequence of numbers, got shape {arr.shape}")
    try:
        arr = arr.astype(np.float64)
    except OverflowError:
        raise ValueError(f"{field} holds a number too large for a float") from None
    if size is not None and arr.size != size:
        raise ValueError(f"{field} must have {size} entries, got {arr.size}")
    if finite and not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero(~np.isfinite(arr))[0])
        raise ValueError(f"{field}[{bad}] must be finite, got {arr[bad]!r}")
    return arr


def state(value, field: str = "x0") -> np.ndarray:
    """A public state [v, alpha, omega, theta, x0, y0]: 6 finite numbers."""
    try:
        return vector(value, field, 6)
    except ValueError as exc:
        if "entries" in str(exc):
            raise ValueError(f"{field} must have 6 entries [v, alpha, omega, theta, x0, y0], "
                             f"got {np.size(value)}") from None
        raise


def choice(value, options: dict, field: str):
    """Map a user-facing string to its enum, or raise ValueError listing the choices (TypeError
    for a value that is neither a string nor one of the enums)."""
    names = ", ".join(map(repr, options))
    if isinstance(value, str):
        try:
            return options[value]
        except KeyError:
            raise ValueError(f"{field} must be one of {names}, got {value!r}") from None
    if not _is_bool(value) and not isinstance(value, (int, float)):
        try:
            if value in options.values():
                return value
        except TypeError:
            pass
    raise InputTypeError(f"{field} must be one of {names}, got {shown(value)}")


def memory_limit() -> int:
    """Bytes a single call may plan to hold: 3/4 of the physical memory (or of RLIMIT_AS when
    that is lower)."""
    try:
        total = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):  # pragma: no cover - non-POSIX
        total = 16 << 30
    try:
        import resource

        soft = resource.getrlimit(resource.RLIMIT_AS)[0]
        if soft != resource.RLIM_INFINITY and soft > 0:
            total = min(total, soft)
    except (ImportError, ValueError, OSError):  # pragma: no cover
        pass
    return int(0.75 * total)


def _bytes(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB", "TB", "PB"):
        if n < 1000 or unit == "PB":
            return f"{n:.3g} {unit}"
        n /= 1000.0
    return f"{n:.3g} EB"  # pragma: no cover


def check_memory(what: str, needed: float, hint: str = "") -> None:
    """ValueError before any work starts when ``needed`` bytes exceed ``memory_limit()``."""
    limit = memory_limit()
    if needed > limit:
        raise ValueError(f"{what} would need about {_bytes(needed)} of memory, more than the {_bytes(limit)} "
                         f"available" + (f": {hint}" if hint else ""))
