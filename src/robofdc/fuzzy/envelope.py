"""The centroid sums of a clipped-max aggregation in O(log n_points), from prefix sums.

The engine (:mod:`robofdc.fuzzy.engine`) needs, for the aggregated output set
``f(p) = max_k min(w_k, mf_k[p])`` on the output grid, the two sums
``S0 = sum_p f(p)`` and ``S1 = sum_p x_p f(p)`` (the trapezoid centroid telescopes to
them). Summing over the grid costs one pass per active set over up to ``n_points``
points (1001 by default), which made the fuzzy systems most of the ANHVSO's and the
adaptive controllers' tick.

The same sums follow from prefix sums of every sampled output set,
``c0[k, p] = sum_{q < p} mf_k[q]`` and ``c1[k, p] = sum_{q < p} x_q mf_k[q]``, once the
grid is cut into runs on which ``f`` is one set's samples or one constant:

* each clipped set ``min(w_k, mf_k)`` is, along the grid, zero, then rising (``mf_k``
  below its cut), then flat (``w_k``), then falling, then zero; the indices where it
  changes are the support ends and the cut crossings (binary searches);
* between two consecutive such indices of all active sets, every clipped set keeps its
  mode. If the sets are **ordered** -- for two sets ``k``, ``j`` with peaks
  ``peak_k <= peak_j``, ``mf_j <= mf_k`` left of ``peak_k`` and ``mf_k <= mf_j`` right of
  ``peak_j``, as for evenly spaced triangles or equal-width Gaussians -- the rising set
  with the leftmost peak bounds every rising set from above, the falling set with the
  rightmost peak every falling one, and the largest cut every flat one. The maximum
  of the falling one ``D`` and the flat one ``C`` is non-increasing, the rising one
  ``I`` non-decreasing, so on the run ``f`` is ``D``, then ``C``, then ``I``, with the two
  switching indices found by binary search.

The result equals the grid sums up to rounding (the sums are regrouped; measured
against the grid path in ``tests/fuzzy/test_fuzzy_envelope.py``). Systems whose sets
are not ordered (checked once, by :func:`prefix_tables`) keep the grid path.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["envelope_sums", "grid_value", "is_ordered", "prefix_tables"]


def is_ordered(mf: np.ndarray, peak: np.ndarray) -> bool:
    """Whether sampled unimodal sets are ordered (see the module docstring).

    Parameters
    ----------
    mf : ndarray of shape (n_out, n_points)
        Sampled output sets.
    peak : ndarray of shape (n_out,), int
        Index of each set's first maximum.
    """
    order = np.argsort(peak, kind="stable")
    for a, k in enumerate(order):
        for j in order[a + 1:]:
            pk, pj = int(peak[k]), int(peak[j])
            if np.any(mf[j, : pk + 1] > mf[k, : pk + 1]) or np.any(mf[k, pj:] > mf[j, pj:]):
                return False
    return True


def prefix_tables(x: np.ndarray, mf: np.ndarray, peak: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Prefix sums of the sampled sets and whether the envelope path applies.

    Parameters
    ----------
    x : ndarray of shape (n_points,)
        Output grid.
    mf : ndarray of shape (n_out, n_points)
        Output sets sampled on ``x`` (unimodal).
    peak : ndarray of shape (n_out,), int

    Returns
    -------
    c0, c1 : ndarray of shape (n_out, n_points + 1)
        ``c0[k, p] = sum_{q < p} mf[k, q]``, ``c1[k, p] = sum_{q < p} x[q] mf[k, q]``.
    cx : ndarray of shape (n_points + 1,)
        ``cx[p] = sum_{q < p} x[q]``.
    ordered : ndarray of shape (1,), int64
        1 if the sets are ordered (the envelope path is exact), else 0.
    """
    n_out, n = mf.shape
    c0 = np.zeros((n_out, n + 1))
    c1 = np.zeros((n_out, n + 1))
    np.cumsum(mf, axis=1, out=c0[:, 1:])
    np.cumsum(mf * x, axis=1, out=c1[:, 1:])
    cx = np.zeros(n + 1)
    np.cumsum(x, out=cx[1:])
    return c0, c1, cx, np.array([1 if is_ordered(mf, peak) else 0], dtype=np.int64)


@numba.njit(cache=True, nogil=True, inline="always")
def grid_value(mf: np.ndarray, work: np.ndarray, o_act: int, o_on: int, n_on: int,
               p: int) -> float:
    """``f(p) = max(0, max_k min(w_k, mf[k, p]))`` over the active sets
    ``k = work[o_on + c]``, ``c < n_on``, with ``w_k = work[o_act + k]``."""
    v = 0.0
    for c in range(n_on):
        k = int(work[o_on + c])
        w = work[o_act + k]
        m = mf[k, p]
        m = w if w < m else m
        v = m if m > v else v
    return v


@numba.njit(cache=True, nogil=True, inline="always")
def envelope_sums(mf, first, last, peak, c0, c1, cx, work, o_act, o_cut, o_on, n_on, lo, hi):
    """``S0 = sum f(p)`` and ``S1 = sum x_p f(p)`` over ``p`` in ``[lo, hi]``.

    Parameters
    ----------
    mf, first, last, peak : ndarray
        The compiled output sets (:class:`~robofdc.fuzzy.engine.CompiledFuzzy`).
    c0, c1, cx : ndarray
        Their prefix sums (:func:`prefix_tables`).
    work : ndarray
        ``work[o_act + k]``: activation ``w_k`` of set ``k``;
        ``work[o_cut + 2 k]``, ``work[o_cut + 2 k + 1]``: first and last index of its
        flat part ``mf_k >= w_k`` (empty, ``peak + 1`` and ``peak``, if it has none);
        ``work[o_on + c]``, ``c < n_on``: the active sets (``w_k > 0``).
    lo, hi : int
        Grid range, inclusive.

    Returns
    -------
    (float, float)
        ``S0``, ``S1``; equal to the sums over the grid up to rounding.
    """
    s0 = 0.0
    s1 = 0.0
    p = lo
    while p <= hi:
        end = hi + 1          # first index after this run
        cval = 0.0            # largest flat level (0: f >= 0 anyway)
        inc = -1              # rising set with the leftmost peak
        dec = -1              # falling set with the rightmost peak
        for c in range(n_on):
            k = int(work[o_on + c])
            f0 = first[k]
            a = int(work[o_cut + 2 * k])
            b1 = int(work[o_cut + 2 * k + 1]) + 1
            l1 = last[k] + 1
            if f0 > p and f0 < end:
                end = f0
            if a > p and a < end:
                end = a
            if b1 > p and b1 < end:
                end = b1
            if l1 > p and l1 < end:
                end = l1
            if p < f0 or p >= l1:
                continue
            if p < a:
                if inc < 0 or peak[k] < peak[inc]:
                    inc = k
            elif p < b1:
                w = work[o_act + k]
                cval = w if w > cval else cval
            elif dec < 0 or peak[k] > peak[dec]:
                dec = k
        v1 = end  # the run is [p, v1)
        # r: first index where the falling set is below the flat level
        r = p
        if dec >= 0:
            a_ = p
            b_ = v1
            while a_ < b_:
                m = (a_ + b_) // 2
                if mf[dec, m] < cval:
                    b_ = m
                else:
                    a_ = m + 1
            r = a_
        # q: first index where the rising set exceeds max(falling, flat)
        q = v1
        if inc >= 0:
            a_ = p
            b_ = v1
            while a_ < b_:
                m = (a_ + b_) // 2
                g = cval
                if dec >= 0 and mf[dec, m] > g:
                    g = mf[dec, m]
                if mf[inc, m] > g:
                    b_ = m
                else:
                    a_ = m + 1
            q = a_
        d1 = r if r < q else q
        if dec >= 0 and d1 > p:
            s0 += c0[dec, d1] - c0[dec, p]
            s1 += c1[dec, d1] - c1[dec, p]
        if q > r and cval > 0.0:
            s0 += cval * (q - r)
            s1 += cval * (cx[q] - cx[r])
        if inc >= 0 and v1 > q:
            s0 += c0[inc, v1] - c0[inc, q]
            s1 += c1[inc, v1] - c1[inc, q]
        p = v1
    return s0, s1
