"""Strict JSON output of the commands (RFC 8259: no NaN or Infinity)."""

from __future__ import annotations

import math

__all__ = ["dumps_strict", "jsonable"]


def jsonable(value):
    """``value`` with NumPy arrays and scalars as lists and numbers, NaN and infinities as None.

    None (JSON ``null``) in planargrasp's JSON means "not available": a probability with no
    defined value (e.g. a direction grid cell where every finger missed) or a bound that cannot
    be computed.
    """
    import numpy as np

    if isinstance(value, dict):
        return {k: jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, np.generic):
        return jsonable(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def dumps_strict(value) -> str:
    """Strict JSON (RFC 8259: no NaN or Infinity; those become null, see `jsonable`)."""
    import json

    return json.dumps(jsonable(value), indent=2, allow_nan=False)
