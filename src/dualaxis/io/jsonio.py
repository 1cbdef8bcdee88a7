"""Strict JSON for results: numpy values converted, non-finite numbers as ``null``."""

from __future__ import annotations

import json
import math

import numpy as np

__all__ = ["dumps", "to_jsonable"]


def to_jsonable(o):
    """A copy of ``o`` made of plain Python values, with NaN/inf replaced by ``None``."""
    if isinstance(o, np.ndarray):
        return to_jsonable(o.tolist())
    if isinstance(o, np.generic):
        return to_jsonable(o.item())
    if isinstance(o, float) and not math.isfinite(o):
        return None
    if isinstance(o, dict):
        return {k: to_jsonable(v) for k, v in o.items()}
    if isinstance(o, list | tuple):
        return [to_jsonable(v) for v in o]
    return o


def dumps(obj) -> str:
    """Indented strict JSON text (no ``NaN``/``Infinity`` tokens)."""
    return json.dumps(to_jsonable(obj), indent=2, allow_nan=False)
