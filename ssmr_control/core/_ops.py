"""Two math namespaces with the same names: one for floats, one for numpy arrays.

Every law and the model are written once against this small interface (:class:`Ops`), so
the scalar path (used by the nodes, microseconds per call, no numpy overhead) and the batch
path (used by sweeps, N robots at once) evaluate exactly the same expression.

A function of the core takes its values as :data:`Real` (all floats or all float64 arrays)
and an ``ops: Ops[Real]`` namespace for the same type: :data:`SCALAR` or :data:`ARRAY`.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Callable, Protocol, TypeVar, Union, cast

import numpy as np
import numpy.typing as npt

__all__ = ["Ops", "Real", "FloatArray", "ScalarOps", "ArrayOps", "SCALAR", "ARRAY"]

TWO_PI = 2.0 * math.pi

#: A float64 array (one value per robot of a batch).
FloatArray = npt.NDArray[np.float64]
#: The value type of the core's functions: a float (scalar path) or a float64 array (batch).
Real = TypeVar("Real", float, "npt.NDArray[np.float64]")
#: A condition of :meth:`Ops.where`: a bool or one bool per element.
Cond = Union[bool, np.bool_, "npt.NDArray[np.bool_]"]

_R = TypeVar("_R")


class Ops(Protocol[_R]):
    """The namespace interface: element-wise math on values of type ``_R``.

    A float argument broadcasts (the target of a batch is one pose): numpy returns a
    float64 scalar for it, which combines with the arrays as a constant array would.
    """

    def sin(self, a: _R | float, /) -> _R: ...
    def cos(self, a: _R | float, /) -> _R: ...
    def atan2(self, y: _R | float, x: _R | float, /) -> _R: ...
    def sqrt(self, a: _R | float, /) -> _R: ...
    def hypot(self, x: _R | float, y: _R | float, /) -> _R: ...
    def fabs(self, a: _R | float, /) -> _R: ...
    def ceil(self, a: _R | float, /) -> _R: ...
    def where(self, cond: Cond, a: _R | float, b: _R | float, /) -> _R: ...
    def maximum(self, a: _R | float, b: _R | float, /) -> _R: ...
    def minimum(self, a: _R | float, b: _R | float, /) -> _R: ...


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
    def where(cond: object, a: float, b: float) -> float:
        return a if cond else b

    @staticmethod
    def maximum(a: float, b: float) -> float:
        return a if a >= b else b

    @staticmethod
    def minimum(a: float, b: float) -> float:
        return a if a <= b else b


# numpy's ufuncs are typed for every input kind at once; here they only see float64 arrays
# (and floats), so they are given that signature. ``cast`` returns the ufunc itself.
_In = Union[FloatArray, float]
_Unary = Callable[[_In], FloatArray]
_Binary = Callable[[_In, _In], FloatArray]
_Where = Callable[[Cond, _In, _In], FloatArray]


class ArrayOps:
    """Element-wise operations from numpy."""

    sin = staticmethod(cast(_Unary, np.sin))
    cos = staticmethod(cast(_Unary, np.cos))
    atan2 = staticmethod(cast(_Binary, np.arctan2))
    sqrt = staticmethod(cast(_Unary, np.sqrt))
    fabs = staticmethod(cast(_Unary, np.abs))

    @staticmethod
    def hypot(x: _In, y: _In) -> FloatArray:
        # sqrt(x*x + y*y) is about twice as fast as np.hypot; poses here are metres, far
        # from overflow.
        return np.sqrt(x * x + y * y)
    ceil = staticmethod(cast(_Unary, np.ceil))
    where = staticmethod(cast(_Where, np.where))
    maximum = staticmethod(cast(_Binary, np.maximum))
    minimum = staticmethod(cast(_Binary, np.minimum))


#: The float namespace, the default ``ops`` of every core function. Typed ``Ops[Any]`` so
#: that it can be the default of an ``Ops[Real]`` parameter (mypy checks a default against
#: each type ``Real`` stands for); the check below keeps it an ``Ops[float]``.
SCALAR: Ops[Any] = ScalarOps()
#: The numpy namespace, for float64 arrays.
ARRAY: Ops[FloatArray] = ArrayOps()

if TYPE_CHECKING:  # static check only: each namespace satisfies Ops for its value type
    _SCALAR_CHECK: Ops[float] = ScalarOps()
    _ARRAY_CHECK: Ops[FloatArray] = ArrayOps()
