"""The two-sided tail of Student's t distribution, for ν > 0 degrees of freedom that need not be whole:

    P(|T_ν| ≥ |t|) = I_x(ν/2, 1/2),   x = ν / (ν + t²),

with ``I_x(a, b)`` the regularised incomplete beta function (DLMF 8.17.2), evaluated by its continued fraction
(DLMF 8.17.22) with the modified Lentz method where it converges fast, ``x < (a + 1) / (a + b + 2)``, and through
``I_x(a, b) = 1 − I_{1−x}(b, a)`` elsewhere. Vectorised over arrays; SciPy is not a dependency.
"""

from __future__ import annotations

import math

import numpy as np

TINY = 1e-300  # Lentz's guard against a zero denominator
TOLERANCE = 1e-14  # relative change of the continued fraction at which it has converged
ITERATIONS = 500  # enough for a, b ≤ 10⁴ to converge to TOLERANCE

_lgamma = np.frompyfunc(math.lgamma, 1, 1)


def log_beta(a, b) -> np.ndarray:
    """``log B(a, b) = log Γ(a) + log Γ(b) − log Γ(a + b)``."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    return np.asarray(_lgamma(a) + _lgamma(b) - _lgamma(a + b), dtype=np.float64)


def _continued_fraction(x: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``1 / (1 + d₁ / (1 + d₂ / (1 + …)))`` with ``d_{2m+1} = −(a + m)(a + b + m) x / ((a + 2m)(a + 2m + 1))`` and
    ``d_{2m} = m (b − m) x / ((a + 2m − 1)(a + 2m))``, by the modified Lentz method."""
    f = np.full(x.shape, TINY)
    c, d = f.copy(), np.zeros(x.shape)
    done = np.zeros(x.shape, dtype=bool)
    for j in range(1, 2 * ITERATIONS + 2):
        if j == 1:
            numerator = np.ones(x.shape)
        else:
            m = (j - 1) // 2
            if (j - 1) % 2:  # d_{2m+1}
                numerator = -(a + m) * (a + b + m) * x / ((a + 2 * m) * (a + 2 * m + 1))
            else:  # d_{2m}
                numerator = m * (b - m) * x / ((a + 2 * m - 1) * (a + 2 * m))
        d = 1.0 + numerator * d
        d = 1.0 / np.where(np.abs(d) < TINY, TINY, d)
        c = 1.0 + numerator / c
        c = np.where(np.abs(c) < TINY, TINY, c)
        delta = c * d
        f = np.where(done, f, f * delta)
        done |= np.abs(delta - 1.0) < TOLERANCE
        if done.all():
            break
    return f


def incomplete_beta(x, a, b) -> np.ndarray:
    """The regularised incomplete beta function ``I_x(a, b)`` for 0 ≤ x ≤ 1 and a, b > 0 (module docstring)."""
    x, a, b = np.broadcast_arrays(*(np.asarray(v, dtype=np.float64) for v in (x, a, b)))
    swap = x >= (a + 1.0) / (a + b + 2.0)
    xs, as_, bs = np.where(swap, 1.0 - x, x), np.where(swap, b, a), np.where(swap, a, b)
    with np.errstate(divide="ignore"):
        log_front = as_ * np.log(xs) + bs * np.log1p(-xs) - log_beta(as_, bs) - np.log(as_)
    value = np.exp(log_front) * _continued_fraction(xs, as_, bs)
    return np.where(swap, 1.0 - value, value)


def t_two_sided(t, dof) -> np.ndarray:
    """``P(|T_ν| ≥ |t|)`` for Student's t with ``dof`` = ν > 0 (module docstring): 1 at t = 0, 0 at |t| = ∞."""
    t, nu = np.broadcast_arrays(np.abs(np.asarray(t, dtype=np.float64)), np.asarray(dof, dtype=np.float64))
    with np.errstate(over="ignore", invalid="ignore"):
        x = np.where(np.isinf(t), 0.0, nu / (nu + t * t))
    return incomplete_beta(x, nu / 2.0, 0.5)
