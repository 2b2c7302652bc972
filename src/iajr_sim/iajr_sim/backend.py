"""Math backends so each right-hand side is written once for scalars and for numpy arrays.

The physics kernels (``fixed_pivot``, ``basketball``, ``tapping``) are written against a small
namespace ``xp`` with ``sin``, ``cos``, ``sqrt``, ``where``, ``maximum``, ``minimum``, ``abs``,
``sign`` and a flag ``scalar``.  ``SCALAR`` maps them onto :mod:`math` (lean pure-Python fast
path for one robot: numpy's per-call overhead dominates at size 1); ``VECTOR`` onto numpy
(``BatchSimulator``: one array element per robot).  In the scalar backend ``where`` evaluates both
branches (they are plain floats already), so kernels keep costly branches behind
``if xp.scalar``.
"""

import math

import numpy as np

__all__ = ['SCALAR', 'VECTOR']


def _where(cond, a, b):
    return a if cond else b


def _sign(v):
    return 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)


class _Scalar:
    scalar = True
    sin = staticmethod(math.sin)
    cos = staticmethod(math.cos)
    sqrt = staticmethod(math.sqrt)
    where = staticmethod(_where)
    maximum = staticmethod(max)
    minimum = staticmethod(min)
    abs = staticmethod(abs)
    sign = staticmethod(_sign)


class _Vector:
    scalar = False
    sin = staticmethod(np.sin)
    cos = staticmethod(np.cos)
    sqrt = staticmethod(np.sqrt)
    where = staticmethod(np.where)
    maximum = staticmethod(np.maximum)
    minimum = staticmethod(np.minimum)
    abs = staticmethod(np.abs)
    sign = staticmethod(np.sign)


SCALAR = _Scalar()
VECTOR = _Vector()
