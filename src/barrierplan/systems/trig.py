r"""Sine and cosine in plain arithmetic, for the jitted loops.

XLA's CPU backend evaluates ``jnp.sin`` and ``jnp.cos`` of float64 by calling the C
library once per element: in a batch of 64 flights that was about 45% of a closed-loop step
(measured with ``perf``), because the calls cannot be vectorised. These versions use only
multiplications, additions, rounding and selections, which XLA fuses and vectorises.

The method is the classical one (Cody and Waite's reduction, then the minimax polynomials
of Sun's fdlibm kernels): :math:`x = k\,\pi/2 + r` with :math:`|r| \le \pi/4`, :math:`\pi/2`
split into three 33-bit parts so that :math:`k \cdot` part is exact for :math:`|k| < 2^{20}`;
then :math:`\sin r` and :math:`\cos r` by degree-13 and degree-14 polynomials, and the
quadrant from :math:`k \bmod 4`. For :math:`|x| < 10^6` the results are within 2 ulp of the
correctly rounded ones (tests check this against NumPy on random arguments); beyond that
the absolute error grows like :math:`|x|` times the machine epsilon, which is the rounding of
the argument itself. Infinities and NaN give NaN, as the C library does.

Derivatives are exact: ``sin_cos`` has a custom JVP (:math:`d\sin = \cos\,dx`,
:math:`d\cos = -\sin\,dx`) in terms of itself, so autodiff of any order stays on these
functions.
"""

from __future__ import annotations

import contextlib
import contextvars

from barrierplan._jax import jax, jnp

_ARITHMETIC = contextvars.ContextVar("barrierplan_trig_arithmetic", default=True)

# pi/2 in three parts of 33 significant bits each (fdlibm's pio2_1, pio2_2, pio2_3), and 2/pi.
_PIO2_1 = 1.57079632673412561417e00
_PIO2_2 = 6.07710050630396597660e-11
_PIO2_3 = 2.02226624871116645580e-21
_INV_PIO2 = 6.36619772367581382433e-01

# Minimax coefficients on [-pi/4, pi/4] (fdlibm's __kernel_sin S1..S6 and __kernel_cos C1..C6).
_S = (-1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04,
      2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10)
_C = (4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05,
      -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11)


def _kernel_sin(r, z):
    p = _S[1] + z * (_S[2] + z * (_S[3] + z * (_S[4] + z * _S[5])))
    return r + (r * z) * (_S[0] + z * p)


def _kernel_cos(z):
    p = z * (_C[0] + z * (_C[1] + z * (_C[2] + z * (_C[3] + z * (_C[4] + z * _C[5])))))
    hz = 0.5 * z
    w = 1.0 - hz
    # w + ((1 - w) - hz): the rounding of 1 - z/2, recovered
    return w + (((1.0 - w) - hz) + z * p)


@contextlib.contextmanager
def library_calls():
    """Within this context (at trace time), :func:`sin_cos` emits XLA's own sine and cosine.

    For code that runs once and is dominated by compilation rather than by the loop: the
    polynomial expands every derivative into more operations for XLA to optimise (the leg
    certifier compiled about 2 s longer with it, measured cold). Results differ by at most
    2 ulp.

    Yields
    ------
    None
        Nothing; the switch is reset on leaving the context.
    """
    token = _ARITHMETIC.set(False)
    try:
        yield
    finally:
        _ARITHMETIC.reset(token)


def sin_cos(x):
    r"""Return :math:`(\sin x, \cos x)` of a float array (elementwise), by arithmetic only.

    Parameters
    ----------
    x : array_like
        Angles, rad (float).

    Returns
    -------
    sin, cos : array
        Same shape as x.

    Examples
    --------
    >>> s, c = sin_cos(jnp.array([0.0, 1.0, 100.0]))
    >>> import numpy as np
    >>> bool(np.allclose(s, np.sin([0.0, 1.0, 100.0]), rtol=0, atol=1e-15))
    True
    """
    if not _ARITHMETIC.get():
        return jnp.sin(x), jnp.cos(x)
    return _sin_cos(x)


@jax.custom_jvp
def _sin_cos(x):
    x = jnp.asarray(x)
    k = jnp.round(x * _INV_PIO2)
    r = ((x - k * _PIO2_1) - k * _PIO2_2) - k * _PIO2_3
    z = r * r
    s, c = _kernel_sin(r, z), _kernel_cos(z)
    q = k - 4.0 * jnp.floor(0.25 * k)  # k mod 4, in {0, 1, 2, 3}
    odd = (q == 1.0) | (q == 3.0)
    sin = jnp.where(odd, c, s)
    cos = jnp.where(odd, s, c)
    sin = jnp.where(q >= 2.0, -sin, sin)
    cos = jnp.where((q == 1.0) | (q == 2.0), -cos, cos)
    # Divided by a 1 that XLA cannot prove (exact for finite x; NaN stays NaN): a division is
    # an "expensive" operation to XLA, which then computes the pair once instead of copying
    # the polynomial into every kernel that reads it (a batched step: 1.41 -> 0.97 us per run,
    # measured against the undivided pair in the same minute).
    one = 0.0 * x + 1.0
    return sin / one, cos / one


@_sin_cos.defjvp
def _sin_cos_jvp(primals, tangents):
    (x,), (dx,) = primals, tangents
    s, c = _sin_cos(x)
    return (s, c), (c * dx, -s * dx)


def sin(x):
    """Return sin x elementwise (see :func:`sin_cos`).

    Parameters
    ----------
    x : array_like
        Angles, rad (float).

    Returns
    -------
    array
        sin x, same shape as x.
    """
    return sin_cos(x)[0]


def cos(x):
    """Return cos x elementwise (see :func:`sin_cos`).

    Parameters
    ----------
    x : array_like
        Angles, rad (float).

    Returns
    -------
    array
        cos x, same shape as x.
    """
    return sin_cos(x)[1]
