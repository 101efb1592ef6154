"""JSON-ready values: what ``json.dumps`` writes the same way in every output."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ['json_float', 'json_ready']


def json_float(v: float | np.floating[Any] | None) -> float | None:
    """``v`` as a Python float, None for None, NaN and Inf (JSON ``null``, SQL ``NULL``).

    >>> json_float(np.float32(0.5)), json_float(2), json_float(float('inf')), json_float(None)
    (0.5, 2.0, None, None)
    """
    return None if v is None or not math.isfinite(v) else float(v)


def json_ready(obj: Any) -> Any:
    """``obj`` with numpy scalars made Python numbers, tuples lists, NaN and Inf None.

    >>> json_ready({'a': (1.0, float('nan')), 'b': np.int64(3)})
    {'a': [1.0, None], 'b': 3}
    """
    if isinstance(obj, Mapping):
        return {str(k): json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_ready(v) for v in obj]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (np.floating, float)):
        return json_float(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    return obj
