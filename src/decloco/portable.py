"""Arithmetic whose bits do not depend on the CPU: sin, cos, tanh, exp, arctan2 and contractions.

numpy picks its loops for transcendental functions at run time by the CPU's features (its own
SIMD tanh on AVX2, Intel's SVML for sin, cos, exp, arctan2 ... on AVX-512), and a matrix product
goes to OpenBLAS, whose kernel is chosen by the CPU too. Each gives other last bits, and a
chaotic episode makes a last bit a different gait after a few seconds. So the episodes'
arithmetic (every controller's targets and preparation, the body's layout, the measures of
an episode) uses these functions instead, written with the operations IEEE 754 rounds
exactly (+, -, *, /, floor, ldexp, comparisons) and sums added in one fixed order (never by BLAS,
nor by numpy's own reductions, whose order depends on the arrays' layout):

- ``exp``, ``tanh``, ``sin``, ``cos``, ``arctan2``: Cephes' algorithms (S. L. Moshier, Cephes
  Math Library 2.8, the double-precision ``exp``, ``tanh``, ``sin``, ``cos``, ``atan`` and
  ``atan2``), within 2 ulp of the correctly rounded value on their tested ranges;
- ``contract``: a product summed over one index, added one term after another in its order.

Each takes ``xp``: with numpy (the C engine) these routines; with another array module (torch on
MuJoCo Warp's device, itself not bitwise portable) its own function.
``tests/test_portable.py`` checks the values against numpy's and the bits under every numpy
CPU-feature mask and OpenBLAS kernel the test machine can run (docs/install.md, "Across machines").
"""

from __future__ import annotations

import numpy as np

_LOG2E = 1.4426950408889634073599
_C1, _C2 = 6.93145751953125e-1, 1.42860682030941723212e-6  # ln 2 in two parts (Cody-Waite)
_EXP_P = (1.26177193074810590878e-4, 3.02994407707441961300e-2, 9.99999999999999999910e-1)
_EXP_Q = (3.00198505138664455042e-6, 2.52448340349684104192e-3, 2.27265548208155028766e-1,
          2.00000000000000000009e0)
_MAXLOG, _MINLOG = 7.09782712893383996843e2, -7.45133219101941108420e2

_TANH_P = (-9.64399179425052238628e-1, -9.92877231001918586564e1, -1.61468768441708447952e3)
_TANH_Q = (1.0, 1.12811678491632931402e2, 2.23548839060100448583e3, 4.84406305325125486048e3)

_SIN = (1.58962301576546568060e-10, -2.50507477628578072866e-8, 2.75573136213857245213e-6,
        -1.98412698295895385996e-4, 8.33333333332211858878e-3, -1.66666666666666307295e-1)
_COS = (-1.13585365213876817300e-11, 2.08757008419747316778e-9, -2.75573141792967388112e-7,
        2.48015872888517045348e-5, -1.38888888888730564116e-3, 4.16666666666665929218e-2)
_DP1, _DP2, _DP3 = 7.85398125648498535156e-1, 3.77489470793079817668e-8, 2.69515142907905952645e-15
_FOPI = 1.27323954473516268615  # 4 / pi
_LOSS = 1.073741824e9  # beyond this Cephes' reduction loses every digit: the result is 0, as Cephes'

_ATAN_P = (-8.750608600031904122785e-1, -1.615753718733365076637e1, -7.500855792314704667340e1,
           -1.228866684490136173410e2, -6.485021904942025371773e1)
_ATAN_Q = (1.0, 2.485846490142306297962e1, 1.650270098316988542046e2, 4.328810604912902668951e2,
           4.853903996359136964868e2, 1.945506571482613964425e2)
_T3P8 = 2.41421356237309504880  # tan(3 pi / 8)
_MOREBITS = 6.123233995736765886130e-17
_PI, _PIO2, _PIO4 = 3.14159265358979323846, 1.57079632679489661923, 7.85398163397448309616e-1


def _polevl(x, coefficients):
    """Horner's rule, highest power first: the same operations in the same order every time."""
    result = np.full_like(x, coefficients[0])
    for c in coefficients[1:]:
        result = result * x + c
    return result


def _float(x) -> np.ndarray:
    return np.asarray(x, dtype=np.float64)


def _quiet(function):
    """Run ``function`` without numpy's floating-point warnings: a diverged episode's NaN or
    infinity goes through as numpy's own functions let it (and comes out NaN or its limit)."""

    def wrapped(*args, **kwargs):
        with np.errstate(all="ignore"):
            return function(*args, **kwargs)

    wrapped.__name__, wrapped.__doc__ = function.__name__, function.__doc__
    return wrapped


@_quiet
def exp(x, xp=np):
    if xp is not np:
        return xp.exp(x)
    x = _float(x)
    clipped = np.clip(x, _MINLOG, _MAXLOG)
    n = np.floor(_LOG2E * clipped + 0.5)
    r = clipped - n * _C1
    r = r - n * _C2
    rr = r * r
    p = r * _polevl(rr, _EXP_P)
    e = 1.0 + 2.0 * (p / (_polevl(rr, _EXP_Q) - p))
    out = np.ldexp(e, np.where(np.isnan(n), 0.0, n).astype(np.int32))
    out = np.where(x > _MAXLOG, np.inf, np.where(x < _MINLOG, 0.0, out))
    return np.where(np.isnan(x), x, out)


@_quiet
def tanh(x, xp=np):
    if xp is not np:
        return xp.tanh(x)
    x = _float(x)
    a = np.abs(x)
    z = x * x
    small = x + x * z * _polevl(z, _TANH_P) / _polevl(z, _TANH_Q)
    large = 1.0 - 2.0 / (exp(2.0 * np.minimum(a, 0.5 * _MAXLOG)) + 1.0)
    out = np.where(a >= 0.625, np.copysign(large, x), small)
    return np.where(np.isnan(x), x, out)


def _octant(a):
    """(j, z): the octant of |x| (0-3) and the reduced argument, Cephes' extended-precision way."""
    y = np.floor(a * _FOPI)
    odd = np.fmod(y, 2.0) == 1.0
    y = np.where(odd, y + 1.0, y)
    j = np.fmod(y, 8.0)
    z = ((a - y * _DP1) - y * _DP2) - y * _DP3
    return j, z


def _sin_cos_kernels(z):
    zz = z * z
    s = z + z * (zz * _polevl(zz, _SIN))
    c = 1.0 - 0.5 * zz + zz * zz * _polevl(zz, _COS)
    return s, c


def _sin_and_cos(x):
    """(sin x, cos x) from one reduction: the octant j, the reduced z and both kernels serve both."""
    x = _float(x)
    a = np.abs(x)
    j, z = _octant(a)
    high = j > 3.0
    j = np.where(high, j - 4.0, j)
    s, c = _sin_cos_kernels(z)
    swapped = (j == 1.0) | (j == 2.0)
    sine = np.where(swapped, c, s)
    cosine = np.where(swapped, s, c)
    sine = np.where(high != (x < 0), -sine, sine)
    cosine = np.where(high != (j > 1.0), -cosine, cosine)
    finite = np.isfinite(x)
    return (np.where(finite, np.where(a > _LOSS, 0.0, sine), np.nan),
            np.where(finite, np.where(a > _LOSS, 0.0, cosine), np.nan))


@_quiet
def sin(x, xp=np):
    if xp is not np:
        return xp.sin(x)
    return _sin_and_cos(x)[0]


@_quiet
def cos(x, xp=np):
    if xp is not np:
        return xp.cos(x)
    return _sin_and_cos(x)[1]


@_quiet
def sincos(x, xp=np):
    """(sin x, cos x), each bit for bit ``sin`` and ``cos``, for the price of one."""
    if xp is not np:
        return xp.sin(x), xp.cos(x)
    return _sin_and_cos(x)


def _atan(x):
    a = np.abs(x)
    high = a > _T3P8
    middle = ~high & (a > 0.66)
    reduced = np.where(high, -1.0 / np.where(high, a, 1.0), np.where(middle, (a - 1.0) / (a + 1.0), a))
    y = np.where(high, _PIO2, np.where(middle, _PIO4, 0.0))
    z = reduced * reduced
    z = z * _polevl(z, _ATAN_P) / _polevl(z, _ATAN_Q)
    z = reduced * z + reduced
    z = z + np.where(high, _MOREBITS, np.where(middle, 0.5 * _MOREBITS, 0.0))
    out = y + z
    return np.where(x < 0, -out, out)


@_quiet
def arctan2(y, x, xp=np):
    """The angle of (x, y) in [-pi, pi], as numpy's ``arctan2`` for finite arguments (odd in y,
    signed zeros included)."""
    if xp is not np:
        return xp.arctan2(y, x)
    y, x = np.broadcast_arrays(_float(y), _float(x))
    ay, ax = np.abs(y), np.abs(x)
    angle = _atan(np.where(x == 0.0, 0.0, ay / np.where(x == 0.0, 1.0, ax)))
    angle = np.where(x < 0.0, _PI - angle, angle)
    on_axis = np.where(ay == 0.0, np.where(np.signbit(x), _PI, 0.0), _PIO2)
    return np.copysign(np.where(x == 0.0, on_axis, angle), y)


def contract(subscripts: str, a, b, xp=np):
    """``einsum(subscripts, a, b)`` for two operands and one summed index: with numpy, the products
    of each value of the summed index added one after another in its order, so every element is
    the same sum in the same order whatever the shapes, strides or batch size (``einsum`` and
    ``sum`` choose their order by the layout: pairwise, or several accumulators)."""
    if xp is not np:
        return xp.einsum(subscripts, a, b)
    inputs, output = subscripts.replace(" ", "").split("->")
    left, right = inputs.split(",")
    summed = set(left) & set(right) - set(output)
    if len(summed) != 1 or len(set(left)) != len(left) or len(set(right)) != len(right) \
            or not set(output) <= set(left) | set(right) or (set(left) | set(right)) - set(output) != summed:
        raise ValueError(f"contract takes two operands and one index summed over both, got {subscripts!r}")
    (k,) = summed
    a, b = _aligned(np.asarray(a, dtype=np.float64), left, k, output), _aligned(np.asarray(b, dtype=np.float64), right, k, output)
    total = a[0] * b[0]
    for index in range(1, a.shape[0]):
        total = total + a[index] * b[index]
    return total


def _aligned(array: np.ndarray, letters: str, summed: str, output: str) -> np.ndarray:
    """``array`` (axes named by ``letters``) as a view with the summed axis first and then the
    output's axes, of length 1 where it has none (so that the products broadcast)."""
    order = [letters.index(summed)] + [letters.index(letter) for letter in output if letter in letters]
    view = array.transpose(order)
    shape = [view.shape[0]] + [array.shape[letters.index(letter)] if letter in letters else 1 for letter in output]
    return view.reshape(shape)


def hypot(x, y):
    """sqrt(x² + y²) from exactly rounded operations (numpy's hypot calls the C library's)."""
    x, y = _float(x), _float(y)
    return np.sqrt(x * x + y * y)
