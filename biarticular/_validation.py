"""Input checks shared by the public functions.

They turn bad arrays into a ``ValueError`` that names the argument, before
numpy broadcasting or Pinocchio can fail somewhere deep (or silently return
NaN).
"""

from __future__ import annotations

import numpy as np


def as_array(name: str, value, trailing: tuple[int, ...] = ()) -> np.ndarray:
    """Return ``value`` as a finite float array whose last axes are ``trailing``.

    Args:
        name: the argument's name, used in the error message.
        value: anything numpy can turn into a float array.
        trailing: the required trailing shape, e.g. ``(2,)`` for joint vectors
            (leading batch dimensions are free).

    Raises:
        ValueError: not numeric (a bool, or an array of bools, is not a
            number here: ``True`` would silently be 1.0), wrong trailing shape,
            NaN or infinite entries.
    """
    if _is_boolean(value):
        raise ValueError(f"{name} must be a numeric array, got a bool: {value!r}")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a numeric array, got {value!r}") from exc
    k = len(trailing)
    if arr.ndim < k or (k and arr.shape[arr.ndim - k :] != tuple(trailing)):
        want = "(..., " + ", ".join(str(t) for t in trailing) + ")" if k else "any shape"
        raise ValueError(f"{name} must have shape {want}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        idx = first_index(~np.isfinite(arr))
        raise ValueError(f"{name} has a non-finite entry {arr[idx]} at index {idx}")
    return arr


def _is_boolean(value) -> bool:
    """A bool, a bool array, or a non-empty list / tuple of bools only."""
    if isinstance(value, (bool, np.bool_)):
        return True
    if isinstance(value, np.ndarray):
        return value.dtype.kind == "b"
    if isinstance(value, (list, tuple)) and value:
        return all(isinstance(x, (bool, np.bool_)) for x in value)
    return False


def as_vector(name: str, value, n: int | None = None) -> np.ndarray:
    """Return ``value`` as a finite float vector of shape (n,) (any length if n is None).

    Raises:
        ValueError: naming the argument: not numeric, not finite, not 1-D or of
            another length.
    """
    arr = as_array(name, value)
    if arr.ndim != 1 or (n is not None and arr.shape[0] != n):
        want = f"({n},)" if n is not None else "(n,)"
        raise ValueError(f"{name} must have shape {want}, got shape {arr.shape}")
    return arr


def as_number(
    name: str,
    value,
    *,
    low: float | None = None,
    low_inclusive: bool = False,
    what: str = "a number",
) -> float:
    """``value`` as a finite float (> low, or >= low if ``low_inclusive``).

    A 0-d array or numpy scalar counts as a number; a bool does not.

    Raises:
        TypeError: not a real number (None, a str, a bool, an array of another shape).
        ValueError: not finite, or out of range; naming the argument.
    """
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
        raise TypeError(f"{name} must be {what}, got {value!r}")
    x = float(value)
    if not np.isfinite(x):
        raise ValueError(f"{name} must be {what}, finite, got {value!r}")
    if low is not None and (x < low if low_inclusive else x <= low):
        sign = ">=" if low_inclusive else ">"
        raise ValueError(f"{name} must be {what} {sign} {low:g}, got {value!r}")
    return x


def as_flag(name: str, value) -> bool:
    """``value`` as a bool; only a real bool (``"no"`` or 0 would be ambiguous).

    Raises:
        TypeError: naming the argument.
    """
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name} must be True or False (a bool), got {value!r}")
    return bool(value)


def as_per(name: str, value, k: int) -> np.ndarray:
    """A scalar or ``k`` values as a finite float (k,) array (a scalar applies to all).

    Raises:
        ValueError: naming the argument: not numeric, not finite, or neither a
            scalar nor of shape (k,).
    """
    arr = as_array(name, value)
    if arr.shape not in ((), (k,)):
        raise ValueError(f"{name} must be a number or {k} numbers, got shape {arr.shape}")
    return np.broadcast_to(arr, (k,)).astype(float)


def first_index(mask: np.ndarray) -> tuple[int, ...]:
    """Index (as a tuple of ints) of the first True entry of ``mask``, for messages
    that name the offending entry; the caller has checked that there is one."""
    return tuple(int(i) for i in np.argwhere(mask)[0])


def batch_shape(*arrays: np.ndarray, trailing: int = 1, names: tuple[str, ...] = ()) -> tuple:
    """Broadcast the leading (batch) shapes of ``arrays``, naming them on failure."""
    shapes = [a.shape[: a.ndim - trailing] for a in arrays]
    try:
        return np.broadcast_shapes(*shapes)
    except ValueError as exc:
        desc = ", ".join(f"{n}: {a.shape}" for n, a in zip(names, arrays, strict=False))
        raise ValueError(f"batch shapes do not broadcast ({desc})") from exc


#: Memory a single record may take by default (bytes): ``simulate``'s and
#: ``verify``'s up-front size check (4 GiB).
MEMORY_LIMIT = 4 * 2**30


def memory_limit(value) -> float:
    """A ``memory_limit`` argument (bytes, > 0), ``MEMORY_LIMIT`` for None.

    Raises:
        TypeError: not a number (a bool is not one).
        ValueError: not finite, or not > 0.
    """
    if value is None:
        return float(MEMORY_LIMIT)
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
        raise TypeError(f"memory_limit must be a number of bytes or None, got {value!r}")
    if not (np.isfinite(value) and value > 0):
        raise ValueError(f"memory_limit must be a finite number of bytes > 0, got {value!r}")
    return float(value)


def format_bytes(n: float) -> str:
    """``n`` bytes for a message: "540 MB", "3.8 GB", "21 TB" (powers of 1000)."""
    for unit in ("B", "kB", "MB", "GB", "TB", "PB"):
        if abs(n) < 1000.0 or unit == "PB":
            return f"{n:.3g} {unit}"
        n /= 1000.0
    return f"{n:.3g} PB"  # pragma: no cover - the loop returns
