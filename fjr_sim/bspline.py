"""B-spline basis functions and their derivatives at many points at once (numpy only).

A spline of degree p on the knots U (non-decreasing, length ncp + p + 1) with coefficients c
is s(t) = Σ_i N_{i,p}(t)·c_i. At a time t in the span [U_k, U_{k+1}) only N_{k−p} … N_k are
nonzero; `basis` gives those p + 1 values and their derivatives, by The NURBS Book's algorithm
A2.3 (Piegl & Tiller, 2nd ed., 1997) vectorized over the points. scipy.interpolate.BSpline is
the tests' reference (not imported here: it costs about a second of import time in every node).
"""

import numpy as np


def clamped_knots(duration, segments, degree):
    """Knots of `segments` equal spans on [0, duration] [s], each end repeated degree + 1 times."""
    inner = np.linspace(0.0, duration, segments + 1)
    inner[-1] = duration  # exactly, whatever linspace rounds
    return np.concatenate([np.zeros(degree), inner, np.full(degree, float(duration))])


def spans(knots, degree, t):
    """Index k of the span [U_k, U_{k+1}) holding each t; t at the last knot takes the last span.

    The first nonzero basis function at t is N_{k−degree}.
    """
    knots = np.asarray(knots, dtype=float)
    count = len(knots) - degree - 1
    return np.clip(np.searchsorted(knots, t, side='right') - 1, degree, count - 1)


def basis(knots, degree, t, order):
    """(span, B): B[d, k, r] = d-th derivative of N_{span_k − degree + r} at t_k, d ≤ order.

    B has shape (order + 1, len(t), degree + 1); t may lie in [U_degree, U_{ncp}].
    """
    U = np.asarray(knots, dtype=float)
    t = np.atleast_1d(np.asarray(t, dtype=float))
    p = degree
    k = spans(U, p, t)
    ndu = np.zeros((p + 1, p + 1, len(t)))
    ndu[0, 0] = 1.0
    left, right = np.zeros((p + 1, len(t))), np.zeros((p + 1, len(t)))
    for j in range(1, p + 1):
        left[j] = t - U[k + 1 - j]
        right[j] = U[k + j] - t
        saved = np.zeros(len(t))
        for r in range(j):
            ndu[j, r] = right[r + 1] + left[j - r]  # a knot difference (lower triangle)
            temp = ndu[r, j - 1] / ndu[j, r]
            ndu[r, j] = saved + right[r + 1] * temp  # a basis value (upper triangle)
            saved = left[j - r] * temp
        ndu[j, j] = saved
    ders = np.zeros((order + 1, len(t), p + 1))
    ders[0] = ndu[:, p].T
    for r in range(p + 1):
        a = np.zeros((2, p + 1, len(t)))
        a[0, 0] = 1.0
        s1, s2 = 0, 1
        for n in range(1, order + 1):
            d = np.zeros(len(t))
            rk, pk = r - n, p - n
            if r >= n:
                a[s2, 0] = a[s1, 0] / ndu[pk + 1, rk]
                d = a[s2, 0] * ndu[rk, pk]
            j1 = 1 if rk >= -1 else -rk
            j2 = n - 1 if r - 1 <= pk else p - r
            for j in range(j1, j2 + 1):
                a[s2, j] = (a[s1, j] - a[s1, j - 1]) / ndu[pk + 1, rk + j]
                d = d + a[s2, j] * ndu[rk + j, pk]
            if r <= pk:
                a[s2, n] = -a[s1, n - 1] / ndu[pk + 1, r]
                d = d + a[s2, n] * ndu[r, pk]
            ders[n, :, r] = d
            s1, s2 = s2, s1
    factor = float(p)
    for n in range(1, order + 1):
        ders[n] *= factor
        factor *= p - n
    return k, ders


def evaluate(knots, degree, coefficients, t, order):
    """Jets (order + 1, m, len(t)) of the splines of the rows of `coefficients`.

    `coefficients` is (m, ncp): one spline per row, e.g. one per joint.
    """
    c = np.asarray(coefficients, dtype=float)
    k, B = basis(knots, degree, t, order)
    window = c[:, (k - degree)[:, None] + np.arange(degree + 1)]  # (m, len(t), degree + 1)
    return np.einsum('dtr,mtr->dmt', B, window)
