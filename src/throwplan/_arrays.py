"""Input checking shared by the batched public functions, and their small array helpers."""

from __future__ import annotations

import numpy as np

from throwplan.errors import InputError


def as_batch(values: object, item_shape: tuple[int, ...], name: str) -> tuple[np.ndarray, bool]:
    """Return a finite float64 C-contiguous array (N, *item_shape) and whether input was single.

    Raises:
        InputError: naming ``name`` when the shape is wrong or a value is NaN/inf.
    """
    try:
        array = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be numeric, got {values!r}") from None
    single = array.shape == item_shape
    if single:
        array = array[None]
    if array.ndim != len(item_shape) + 1 or array.shape[1:] != item_shape:
        raise InputError(
            f"{name} must have shape {item_shape} or (N, {', '.join(map(str, item_shape))}), "
            f"got {array.shape}"
        )
    if not np.isfinite(array).all():  # the method: a microsecond less than np.all()
        bad = np.argwhere(~np.isfinite(array))[0]
        raise InputError(f"{name} must be finite, got {array[tuple(bad)]} at index {tuple(bad.tolist())}")
    return np.ascontiguousarray(array), single


def as_point(values: object, name: str, size: int = 3) -> np.ndarray:
    """Return one finite float64 vector of ``size`` components.

    Raises:
        InputError: naming ``name`` when it is not numeric, not of shape (size,), or not
            finite.
    """
    try:
        array = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be {size} numbers, got {values!r}", field=name,
                         value=values) from None
    if array.shape != (size,):
        raise InputError(f"{name} must be one point of shape ({size},), got shape "
                         f"{array.shape}", field=name, value=values, allowed=f"shape ({size},)")
    if not np.isfinite(array).all():  # the method: a microsecond less than np.all()
        raise InputError(f"{name} must be finite, got {array.tolist()}", field=name,
                         value=values)
    return array


def read_only(tree):
    """``tree`` (an array, or nested tuples and named tuples holding arrays) with every
    array a read-only view of itself, everything else as it was.

    Numba compiles a kernel once per tuple of argument *types*, and an array's type
    includes whether it is writable: kernel inputs built from a robot's frozen arrays on
    one path and from fresh arrays on another compiled every throw kernel twice
    (docs/benchmarks.md, session 16). Inputs the kernels only read are therefore handed
    over read-only, always.
    """
    if isinstance(tree, np.ndarray):
        view = tree.view()
        view.flags.writeable = False
        return view
    if isinstance(tree, tuple):
        items = [read_only(item) for item in tree]
        return type(tree)(*items) if hasattr(tree, "_fields") else tuple(items)
    return tree


def cross(a, b) -> np.ndarray:
    """a x b over the last axis of (N, 3) or (3,) arrays, as np.cross gives it.

    np.cross moves and normalises axes on every call: it took most of fitting a held
    arm's frames (cProfile, 7R throws).
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out
