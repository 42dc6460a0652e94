"""Two math namespaces with the same names: one for floats, one for numpy arrays.

Every law and the model are written once against this small interface, so the scalar
path (used by the nodes, microseconds per call, no numpy overhead) and the batch path
(used by sweeps, N robots at once) evaluate exactly the same expression.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["ScalarOps", "ArrayOps", "SCALAR", "ARRAY"]

TWO_PI = 2.0 * math.pi


class ScalarOps:
    """Float operations from :mod:`math`."""

    sin = staticmethod(math.sin)
    cos = staticmethod(math.cos)
    atan2 = staticmethod(math.atan2)
    sqrt = staticmethod(math.sqrt)
    hypot = staticmethod(math.hypot)
    fabs = staticmethod(math.fabs)

    @staticmethod
    def ceil(a: float) -> float:
        # math.ceil raises on inf/nan; numpy passes them through. Do the same.
        return float(math.ceil(a)) if math.isfinite(a) else a

    @staticmethod
    def where(cond: Any, a: Any, b: Any) -> Any:
        return a if cond else b

    @staticmethod
    def maximum(a: float, b: float) -> float:
        return a if a >= b else b

    @staticmethod
    def minimum(a: float, b: float) -> float:
        return a if a <= b else b


class ArrayOps:
    """Element-wise operations from numpy."""

    sin = staticmethod(np.sin)
    cos = staticmethod(np.cos)
    atan2 = staticmethod(np.arctan2)
    sqrt = staticmethod(np.sqrt)
    fabs = staticmethod(np.abs)

    @staticmethod
    def hypot(x: Any, y: Any) -> Any:
        # sqrt(x*x + y*y) is about twice as fast as np.hypot; poses here are metres, far
        # from overflow.
        return np.sqrt(x * x + y * y)
    ceil = staticmethod(np.ceil)
    where = staticmethod(np.where)
    maximum = staticmethod(np.maximum)
    minimum = staticmethod(np.minimum)


SCALAR = ScalarOps()
ARRAY = ArrayOps()
