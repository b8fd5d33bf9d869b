"""Fast Mamdani inference for two-input, one-output rule tables.

The engine evaluates the fuzzy systems of :mod:`robofdc.fuzzy.tables` (the ANHVSO
tuning table, paper Table 1, and the FBVSC PD-fuzzy table, paper Table 2) inside
1 kHz observer and controller loops. It reproduces the numerics of scikit-fuzzy's
``ControlSystemSimulation`` with ``defuzzify_method='centroid'`` (scikit-fuzzy 0.5):

1. **Fuzzification.** Each crisp input is clamped to its universe and its membership
   in every input set is evaluated in closed form (triangular or Gaussian).
2. **Rules.** Rule ``(i, j)`` fires with strength ``min(mu_e[i], mu_de[j])``
   (AND = min); the activation of an output set is the max over the rules that name
   it (accumulation = max).
3. **Implication and aggregation.** Each output set, sampled on the discretised
   output universe ``x`` of ``n_points`` points, is clipped at its activation
   (implication = min) and the clipped sets are combined by max.
4. **Centroid.** Like scikit-fuzzy, the points where each sampled (piecewise-linear)
   output set crosses its clipping level are inserted into ``x``, and the centroid of
   the aggregated set is integrated exactly for the piecewise-linear curve through the
   refined points (``skfuzzy.defuzzify.centroid``).

The result equals scikit-fuzzy's up to floating-point rounding (about 1e-15 of the
output range, measured in ``tests/fuzzy/test_fuzzy_engine.py``) for triangular input
sets, whose closed form is what scikit-fuzzy's linear interpolation of the sampled
set gives when the vertices are on its input grid. For Gaussian input sets the
closed form is used, while scikit-fuzzy interpolates the sampled set; the two agree
exactly only at its grid points.

The sums of step 4 come from prefix sums of the sampled output sets when the sets are
ordered (evenly spaced triangles, equal-width Gaussians: the paper's two tables),
in ``O(n_out log n_points)`` (:mod:`robofdc.fuzzy.envelope`); otherwise from one pass
over the output grid per active set. The two agree to rounding (2e-15 of the range
measured, ``tests/fuzzy/test_fuzzy_envelope.py``). ``bench/bench_fuzzy.py`` times both
and scikit-fuzzy (about 30 ms per evaluation) in one run: for Table 1 at 1001 points
the prefix sums are about 4x faster than the grid pass, for Table 2 about 1.3x.
:func:`evaluate_scalar` allocates its scratch and, called from another kernel,
reference-counts the system's arrays on every call; kernels that evaluate a system
once per joint allocate the scratch once (:func:`fuzzy_scratch`) and call
:func:`evaluate_into` (compiled once, its helpers inlined into it, without reference
counting). No function holds shared state, all release the GIL, so threads may call
them concurrently.

Conventions
-----------
* **Saturation.** Inputs outside their universe are clamped to the nearest edge, so
  the system behaves as a saturating fuzzy controller: the output for ``e`` beyond
  the universe equals the output at the edge. This is the behaviour of scikit-fuzzy's
  ``clip_to_bounds=True``.
* **No rule fires.** When the aggregated output set is empty (impossible for covering
  input sets and a full rule table, possible with ``-1`` "no rule" cells), the result
  is the midpoint of the output universe, ``(out_lo + out_hi) / 2`` (0 N*m for
  Table 2). scikit-fuzzy raises in that case.
* **NaN.** A NaN input gives a NaN output.

Use from numba
--------------
:func:`evaluate_scalar` and :func:`evaluate_batch` are ``numba.njit`` functions over a
:class:`CompiledFuzzy` tuple of arrays; other kernels take that tuple as an argument
and call them directly::

    fz = table2_pd().compiled()

    @numba.njit
    def control_step(fz, e, de):
        return evaluate_scalar(fz, e, de)

Every :class:`CompiledFuzzy` has the same numba type, so one compilation serves all
systems.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from robofdc.errors import bad
from robofdc.fuzzy.envelope import envelope_sums, grid_value

__all__ = [
    "SHAPE_CODES",
    "CompiledFuzzy",
    "evaluate",
    "evaluate_batch",
    "evaluate_into",
    "evaluate_scalar",
    "fuzzy_scratch",
    "membership",
    "sample_membership",
]

#: Integer codes of the membership-function shapes in :attr:`CompiledFuzzy.e_kind`
#: and :attr:`CompiledFuzzy.e_dot_kind`.
SHAPE_CODES = {"tri": 0, "gauss": 1}
_TRI = 0
_GAUSS = 1

# skfuzzy.defuzzify.centroid divides the moment by max(area, eps).
_EPS = float(np.finfo(np.float64).eps)


class CompiledFuzzy(NamedTuple):
    """A fuzzy system as arrays, the argument of the compiled evaluation functions.

    Built by :meth:`robofdc.fuzzy.system.FuzzySystem.compiled`; not meant to be
    assembled by hand. ``n_e``, ``n_de`` are the numbers of input sets, ``n_out`` the
    number of output sets and ``n_points`` the size of the output grid.

    Attributes
    ----------
    e_range : ndarray of shape (2,), float64
        Universe ``[lo, hi]`` of the first input (error ``e``), in its unit.
    e_kind : ndarray of shape (n_e,), int64
        Shape of each input set, a value of :data:`SHAPE_CODES`.
    e_params : ndarray of shape (n_e, 3), float64
        ``(a, b, c)`` of a triangle (feet ``a``, ``c``, peak ``b``), or
        ``(mean, sigma, 0)`` of a Gaussian, in the input's unit.
    e_dot_range, e_dot_kind, e_dot_params : ndarray
        The same for the second input (change of error ``e_dot``), ``n_de`` sets.
    rules : ndarray of shape (n_e, n_de), int64
        ``rules[i, j]`` is the output set of the rule "if e is set i and e_dot is set
        j", or -1 for no rule.
    out_range : ndarray of shape (2,), float64
        Output universe ``[lo, hi]``, in the output's unit.
    out_x : ndarray of shape (n_points,), float64
        Discretised output universe ``numpy.linspace(lo, hi, n_points)`` (uniform:
        the centroid sums rely on it).
    out_mf : ndarray of shape (n_out, n_points), float64
        Output sets sampled on ``out_x``; each row is unimodal (non-decreasing up to
        ``out_peak``, non-increasing after).
    out_first, out_last : ndarray of shape (n_out,), int64
        First and last index where ``out_mf[k] > 0``.
    out_peak : ndarray of shape (n_out,), int64
        Index of the first maximum of ``out_mf[k]``.
    out_c0, out_c1 : ndarray of shape (n_out, n_points + 1), float64
        Prefix sums of ``out_mf[k]`` and ``out_x * out_mf[k]``
        (:func:`robofdc.fuzzy.envelope.prefix_tables`).
    out_cx : ndarray of shape (n_points + 1,), float64
        Prefix sums of ``out_x``.
    ordered : ndarray of shape (1,), int64
        1 if the output sets are ordered, so that the centroid sums come from the
        prefix sums (:mod:`robofdc.fuzzy.envelope`); 0: summed over the grid.
    """

    e_range: np.ndarray
    e_kind: np.ndarray
    e_params: np.ndarray
    e_dot_range: np.ndarray
    e_dot_kind: np.ndarray
    e_dot_params: np.ndarray
    rules: np.ndarray
    out_range: np.ndarray
    out_x: np.ndarray
    out_mf: np.ndarray
    out_first: np.ndarray
    out_last: np.ndarray
    out_peak: np.ndarray
    out_c0: np.ndarray
    out_c1: np.ndarray
    out_cx: np.ndarray
    ordered: np.ndarray

    @property
    def n_points(self) -> int:
        """Number of points of the output grid."""
        return int(self.out_x.shape[0])


# --------------------------------------------------------------------------------------
# Membership functions
# --------------------------------------------------------------------------------------


@numba.njit(cache=True, nogil=True, inline="always")
def membership(kind: np.ndarray, params: np.ndarray, k: int, x: float) -> float:
    """Membership degree of ``x`` in set ``k`` of a variable, in closed form.

    Parameters
    ----------
    kind : ndarray of shape (n_sets,), int64
        :data:`SHAPE_CODES` values: 0 triangle, 1 Gaussian.
    params : ndarray of shape (n_sets, 3)
        ``(a, b, c)`` with ``a <= b <= c`` for a triangle, ``(mean, sigma, _)`` for a
        Gaussian. ``a == b`` (or ``b == c``) is a shoulder: the set is 1 at ``b`` and
        0 left (right) of it, which at a universe edge acts as a saturating shoulder
        because inputs are clamped.
    k : int
        Set index.
    x : float
        Crisp value, same unit as ``params``.

    Returns
    -------
    float
        Degree in ``[0, 1]``; the same expressions as ``skfuzzy.trimf`` and
        ``skfuzzy.gaussmf``.
    """
    # Arrays are indexed, not sliced: a view costs reference counting in a hot loop.
    if kind[k] == _TRI:
        a = params[k, 0]
        b = params[k, 1]
        c = params[k, 2]
        if x == b:
            return 1.0
        if a < x and x < b:
            return (x - a) / (b - a)
        if b < x and x < c:
            return (c - x) / (c - b)
        return 0.0
    d = x - params[k, 0]
    s = params[k, 1]
    return np.exp(-(d * d) / (2.0 * (s * s)))


def sample_membership(kind: str, params: tuple[float, ...], x: np.ndarray) -> np.ndarray:
    """Sample one set on a grid, as scikit-fuzzy's ``trimf`` / ``gaussmf`` do.

    Parameters
    ----------
    kind : {"tri", "gauss"}
        Set shape.
    params : tuple of float
        ``(a, b, c)`` for ``"tri"``, ``(mean, sigma)`` for ``"gauss"``.
    x : ndarray of shape (n,)
        Grid, same unit as ``params``.

    Returns
    -------
    ndarray of shape (n,)
        Membership degrees.
    """
    x = np.asarray(x, dtype=np.float64)
    if kind == "tri":
        a, b, c = (float(p) for p in params)
        y = np.zeros(x.shape[0])
        if a != b:
            idx = np.nonzero((a < x) & (x < b))[0]
            y[idx] = (x[idx] - a) / (b - a)
        if b != c:
            idx = np.nonzero((b < x) & (x < c))[0]
            y[idx] = (c - x[idx]) / (c - b)
        y[x == b] = 1.0
        return y
    if kind == "gauss":
        mean, sigma = (float(p) for p in params[:2])
        return np.exp(-((x - mean) ** 2.0) / (2.0 * sigma**2.0))
    raise bad("kind", "one of 'tri', 'gauss'", kind)


# --------------------------------------------------------------------------------------
# Compiled kernels
# --------------------------------------------------------------------------------------


@numba.njit(cache=True, nogil=True, inline="always")
def _clamp(x: float, rng: np.ndarray) -> float:
    if x < rng[0]:
        return rng[0]
    if x > rng[1]:
        return rng[1]
    return x


@numba.njit(cache=True, nogil=True, inline="always")
def _segment(x1: float, x2: float, y1: float, y2: float) -> tuple[float, float]:
    """Area and first moment of the linear piece through (x1, y1), (x2, y2)."""
    h = x2 - x1
    return 0.5 * h * (y1 + y2), h * (x1 * (2.0 * y1 + y2) + x2 * (y1 + 2.0 * y2)) / 6.0


# The grid loops below run over slices from index 0: with an index of unknown sign
# numba keeps its negative-index wraparound in the loop, which stops LLVM from
# vectorising it (measured 3-4x slower).
# Reassociation lets LLVM vectorise the two sums (a strict left-to-right sum is a
# latency-bound chain); it changes the result by rounding only. No other fast-math
# flag: NaN handling must stay IEEE.
@numba.njit(cache=True, nogil=True, fastmath={"reassoc", "contract", "nsz"})
def _grid_integrals(x: np.ndarray, f: np.ndarray) -> tuple[float, float]:
    """Area and first moment of the piecewise-linear curve through (x, f).

    ``x`` is uniform (``numpy.linspace``), so summing the trapezoid pieces
    ``h (y1 + y2) / 2`` and ``h (x1 (2 y1 + y2) + x2 (y1 + 2 y2)) / 6`` (exact for
    a linear piece, the sums of ``skfuzzy.defuzzify.centroid``) telescopes to the
    weighted sums below; the difference is rounding (the grid's own spacing error).
    """
    n = x.shape[0]
    s0 = 0.0
    s1 = 0.0
    for p in range(n):
        s0 += f[p]
        s1 += x[p] * f[p]
    h = (x[n - 1] - x[0]) / (n - 1)
    area = h * (s0 - 0.5 * (f[0] + f[n - 1]))
    moment = h * (s1 - 0.5 * (x[0] * f[0] + x[n - 1] * f[n - 1]) + h * (f[0] - f[n - 1]) / 6.0)
    return area, moment


@numba.njit(cache=True, nogil=True)
def _clip_max(row: np.ndarray, w: float, f: np.ndarray) -> None:
    """f = max(f, min(row, w)), elementwise; row and f of equal length."""
    for p in range(f.shape[0]):
        v = row[p]
        v = w if w < v else v
        f[p] = v if v > f[p] else f[p]


# Branch-free binary searches (the data-dependent branch compiles to a conditional
# move; the loop runs a fixed log2(n) times).
@numba.njit(cache=True, nogil=True, inline="always")
def _first_at_least(mf: np.ndarray, k: int, hi: int, w: float) -> int:
    """Smallest p in [0, hi] with mf[k, p] >= w; mf[k] non-decreasing on [0, hi],
    mf[k, hi] >= w."""
    base = 0
    n = hi + 1
    while n > 1:
        half = n // 2
        base = base + half if mf[k, base + half] < w else base
        n -= half
    return base + 1 if mf[k, base] < w else base


@numba.njit(cache=True, nogil=True, inline="always")
def _last_at_least(mf: np.ndarray, k: int, lo: int, w: float) -> int:
    """Largest p in [lo, n-1] with mf[k, p] >= w; mf[k] non-increasing on
    [lo, n-1], mf[k, lo] >= w."""
    base = lo
    n = mf.shape[1] - lo
    while n > 1:
        half = n // 2
        base = base + half if mf[k, base + half] >= w else base
        n -= half
    # base is now the last index >= w (mf[k, lo] >= w guarantees one exists).
    return base


@numba.njit(cache=True, nogil=True, inline="always")
def _aggregate_at(fz: CompiledFuzzy, work: np.ndarray, o_act: int, s: int, xc: float) -> float:
    """Aggregated output set at ``xc`` in grid segment ``s``, interpolated per set.

    Each clipped set is interpolated linearly between its grid samples (the
    ``numpy.interp`` scikit-fuzzy uses), then clipped and combined by max.
    """
    x = fz.out_x
    mf = fz.out_mf
    val = 0.0
    for k in range(mf.shape[0]):
        w = work[o_act + k]
        if w <= 0.0 or s < fz.out_first[k] - 1 or s > fz.out_last[k]:
            continue
        slope = (mf[k, s + 1] - mf[k, s]) / (x[s + 1] - x[s])
        v = slope * (xc - x[s]) + mf[k, s]
        if v > w:
            v = w
        if v > val:
            val = v
    return val


@numba.njit(cache=True, nogil=True, inline="always")
def _add_crossing(
    fz: CompiledFuzzy, work: np.ndarray, o_cross: int, n: int, k: int, s: int, w: float
) -> int:
    """Store, as the n-th (segment, x) pair, where mf[k] crosses w in segment s.

    Same expression as ``skfuzzy.fuzzymath.fuzzy_ops._interp_universe_fast``.
    """
    x = fz.out_x
    mf = fz.out_mf
    work[o_cross + 2 * n] = s
    work[o_cross + 2 * n + 1] = x[s] + (w - mf[k, s]) * (x[s + 1] - x[s]) / (
        mf[k, s + 1] - mf[k, s]
    )
    return n + 1


@numba.njit(cache=True, nogil=True, _nrt=False)
def evaluate_into(
    fz: CompiledFuzzy, e: float, de: float, f: np.ndarray, work: np.ndarray
) -> float:
    """:func:`evaluate_scalar` over caller-provided scratch (from :func:`fuzzy_scratch`).

    For kernels that evaluate a system many times per call (one per joint): the
    scratch is allocated once. Its helpers are inlined into it; it is not inlined
    into its callers: numba inlines at IR level, and every call site of this body
    re-types and re-optimises the whole tree (measured: the backstepping tick took
    97 s to compile with its three sites inlined, 2.5 s calling it). It is compiled
    without numba's reference counting (it allocates nothing; its callers hold the
    arrays): a call then costs no atomic counting of the system's arrays, and measured
    as fast as the inlined body (``bench/bench_fuzzy.py``: 0.94-1.03 against
    1.01-1.04 us per Table 1 evaluation from an njit loop, in the same run).

    ``f`` holds the aggregated set on the grid (``n_points`` float64 entries; one for
    ordered systems, which do not use it), ``work`` at least :func:`_work_size`.
    Small scratch is indexed through offsets in ``work``; slices are taken only around
    the long grid loops (a view costs reference counting, negligible there).
    """
    if e != e or de != de:
        return np.nan
    e = _clamp(e, fz.e_range)
    de = _clamp(de, fz.e_dot_range)

    n_e, n_de = fz.rules.shape
    n_out, n_pts = fz.out_mf.shape
    x = fz.out_x
    mf = fz.out_mf
    # work = [mu_de: (index, degree) of the e_dot sets that fire (2 n_de) | act (n_out)
    #         | crossings (2 * 2 * n_out) | cuts (2 * n_out) | indices of active sets (n_out)]
    o_mu = 0
    o_act = o_mu + 2 * n_de
    o_cross = o_act + n_out
    o_cut = o_cross + 4 * n_out
    o_on = o_cut + 2 * n_out

    # Rules: AND = min, accumulation = max, over the sets the inputs touch.
    n_j = 0
    for j in range(n_de):
        mj = membership(fz.e_dot_kind, fz.e_dot_params, j, de)
        if mj > 0.0:
            work[o_mu + 2 * n_j] = j
            work[o_mu + 2 * n_j + 1] = mj
            n_j += 1
    for k in range(n_out):
        work[o_act + k] = 0.0
    for i in range(n_e):
        mi = membership(fz.e_kind, fz.e_params, i, e)
        if mi <= 0.0:
            continue
        for c in range(n_j):
            k = fz.rules[i, int(work[o_mu + 2 * c])]
            if k < 0:
                continue
            mj = work[o_mu + 2 * c + 1]
            w = mi if mi < mj else mj
            if w > work[o_act + k]:
                work[o_act + k] = w

    # Grid range touched by the active sets, one point of margin for the feet.
    lo = n_pts
    hi = -1
    n_on = 0
    for k in range(n_out):
        if work[o_act + k] > 0.0:
            lo = min(lo, fz.out_first[k])
            hi = max(hi, fz.out_last[k])
            work[o_on + n_on] = k
            n_on += 1
    if hi < 0:
        return 0.5 * (fz.out_range[0] + fz.out_range[1])
    lo = max(lo - 1, 0)
    hi = min(hi + 1, n_pts - 1)

    # Implication = min (clip), aggregation = max; the centroid of the piecewise-linear
    # curve through the grid points, from the sums S0 = sum f, S1 = sum x f.
    # work[o_cut + 2k : + 2] = the flat part [a, b] of clipped set k (mf >= w)
    ordered = fz.ordered[0] == 1
    for c in range(n_on):
        k = int(work[o_on + c])
        w = work[o_act + k]
        pk = fz.out_peak[k]
        if mf[k, pk] >= w:
            work[o_cut + 2 * k] = _first_at_least(mf, k, pk, w)
            work[o_cut + 2 * k + 1] = _last_at_least(mf, k, pk, w)
        else:
            work[o_cut + 2 * k] = pk + 1
            work[o_cut + 2 * k + 1] = pk
    if ordered:
        s0, s1 = envelope_sums(mf, fz.out_first, fz.out_last, fz.out_peak, fz.out_c0,
                               fz.out_c1, fz.out_cx, work, o_act, o_cut, o_on, n_on, lo, hi)
        f_lo = grid_value(mf, work, o_act, o_on, n_on, lo)
        f_hi = grid_value(mf, work, o_act, o_on, n_on, hi)
        h = (x[hi] - x[lo]) / (hi - lo)
        area = h * (s0 - 0.5 * (f_lo + f_hi))
        moment = h * (s1 - 0.5 * (x[lo] * f_lo + x[hi] * f_hi) + h * (f_lo - f_hi) / 6.0)
    else:
        f[lo : hi + 1] = 0.0
        for k in range(n_out):
            w = work[o_act + k]
            if w > 0.0:
                p0 = fz.out_first[k]
                p1 = fz.out_last[k] + 1
                _clip_max(mf[k, p0:p1], w, f[p0:p1])
        area, moment = _grid_integrals(x[lo : hi + 1], f[lo : hi + 1])

    # scikit-fuzzy also inserts, for every clipped set, the points where its sampled
    # curve crosses the clipping level; re-integrate the segments that contain them.
    n_cross = 0
    for c in range(n_on):
        k = int(work[o_on + c])
        w = work[o_act + k]
        if mf[k, fz.out_peak[k]] < w:
            continue  # never reaches the cut: no new point
        p1 = int(work[o_cut + 2 * k])
        if p1 > 0:
            n_cross = _add_crossing(fz, work, o_cross, n_cross, k, p1 - 1, w)
        p2 = int(work[o_cut + 2 * k + 1])
        if p2 < n_pts - 1:
            n_cross = _add_crossing(fz, work, o_cross, n_cross, k, p2, w)
    # Sort the (segment, x) pairs; insertion sort, n_cross <= 2 * n_out.
    for a in range(1, n_cross):
        s_a = work[o_cross + 2 * a]
        x_a = work[o_cross + 2 * a + 1]
        b = a - 1
        while b >= 0:
            s_b = work[o_cross + 2 * b]
            if s_b < s_a or (s_b == s_a and work[o_cross + 2 * b + 1] <= x_a):
                break
            work[o_cross + 2 * b + 2] = s_b
            work[o_cross + 2 * b + 3] = work[o_cross + 2 * b + 1]
            b -= 1
        work[o_cross + 2 * b + 2] = s_a
        work[o_cross + 2 * b + 3] = x_a
    c = 0
    while c < n_cross:
        s = int(work[o_cross + 2 * c])
        f_s = grid_value(mf, work, o_act, o_on, n_on, s) if ordered else f[s]
        f_s1 = grid_value(mf, work, o_act, o_on, n_on, s + 1) if ordered else f[s + 1]
        a_s, m_s = _segment(x[s], x[s + 1], f_s, f_s1)
        area -= a_s
        moment -= m_s
        x_prev = x[s]
        y_prev = f_s
        while c < n_cross and int(work[o_cross + 2 * c]) == s:
            xc = work[o_cross + 2 * c + 1]
            c += 1
            if xc <= x_prev or xc >= x[s + 1]:
                continue  # a grid point or a duplicate: no new point
            yc = _aggregate_at(fz, work, o_act, s, xc)
            a_s, m_s = _segment(x_prev, xc, y_prev, yc)
            area += a_s
            moment += m_s
            x_prev = xc
            y_prev = yc
        a_s, m_s = _segment(x_prev, x[s + 1], y_prev, f_s1)
        area += a_s
        moment += m_s

    if area <= 0.0:
        return 0.5 * (fz.out_range[0] + fz.out_range[1])
    return moment / max(area, _EPS)


@numba.njit(cache=True, nogil=True)
def _work_size(fz: CompiledFuzzy) -> int:
    return 2 * fz.rules.shape[1] + 8 * fz.out_mf.shape[0]


@numba.njit(cache=True, nogil=True)
def fuzzy_scratch(fz: CompiledFuzzy) -> tuple[np.ndarray, np.ndarray]:
    """The scratch ``(f, work)`` that :func:`evaluate_into` needs for ``fz``."""
    return np.empty(1 if fz.ordered[0] == 1 else fz.out_x.shape[0]), np.empty(_work_size(fz))


@numba.njit(cache=True, nogil=True)
def evaluate_scalar(fz: CompiledFuzzy, e: float, e_dot: float) -> float:
    """Evaluate a fuzzy system at one input pair (numba-compiled).

    Callable from plain Python and from other ``numba.njit`` functions.

    Parameters
    ----------
    fz : CompiledFuzzy
        The system's arrays, from :meth:`FuzzySystem.compiled`.
    e : float
        Error, in the unit of the first input; clamped to ``fz.e_range``.
    e_dot : float
        Change of error, in the unit of the second input; clamped to
        ``fz.e_dot_range``.

    Returns
    -------
    float
        Centroid of the aggregated output set, in the output's unit; the midpoint of
        ``fz.out_range`` if no rule fires, NaN if an input is NaN.
    """
    f, work = fuzzy_scratch(fz)
    return evaluate_into(fz, e, e_dot, f, work)


@numba.njit(cache=True, nogil=True)
def evaluate_batch(fz: CompiledFuzzy, e: np.ndarray, e_dot: np.ndarray, out: np.ndarray) -> None:
    """Evaluate a fuzzy system at many input pairs (numba-compiled).

    Parameters
    ----------
    fz : CompiledFuzzy
        The system's arrays, from :meth:`FuzzySystem.compiled`.
    e, e_dot : ndarray of shape (n,), float64
        Inputs, as in :func:`evaluate_scalar`.
    out : ndarray of shape (n,), float64
        Written with the outputs; may be one of the inputs.
    """
    f, work = fuzzy_scratch(fz)
    for n in range(e.shape[0]):
        out[n] = evaluate_into(fz, e[n], e_dot[n], f, work)


# --------------------------------------------------------------------------------------
# Python API
# --------------------------------------------------------------------------------------


def evaluate(system, e, e_dot) -> np.ndarray:
    """Evaluate a fuzzy system on arrays of inputs of any shape.

    Parameters
    ----------
    system : FuzzySystem or CompiledFuzzy
        The rule table (:class:`robofdc.fuzzy.system.FuzzySystem`) or its arrays.
    e : float or array_like of shape (...)
        Error, in the unit of the system's first input. Values outside its universe
        are clamped to the edge (saturating controller).
    e_dot : float or array_like of shape (...)
        Change of error, in the unit of the second input, clamped likewise;
        broadcast against ``e``.

    Returns
    -------
    ndarray of shape (...), float64
        Output, in the unit of the system's output variable, with the broadcast shape
        of ``e`` and ``e_dot`` (shape ``()`` for two scalars). Where no rule fires
        the output is the midpoint of the output universe.
    """
    if isinstance(system, CompiledFuzzy):
        fz = system
    elif callable(getattr(system, "compiled", None)):
        fz = system.compiled()
    else:
        raise bad("system", "a FuzzySystem or CompiledFuzzy", type(system).__name__)
    arrays = []
    for label, value in (("e", e), ("e_dot", e_dot)):
        try:
            arrays.append(np.asarray(value, dtype=np.float64))
        except (TypeError, ValueError):
            raise bad(label, "real numbers", value) from None
    try:
        e_arr, de_arr = np.broadcast_arrays(*arrays)
    except ValueError:
        raise bad(
            "e, e_dot", "shapes that broadcast together", (arrays[0].shape, arrays[1].shape)
        ) from None
    shape = e_arr.shape
    out = np.empty(e_arr.size)
    evaluate_batch(
        fz, np.ascontiguousarray(e_arr).ravel(), np.ascontiguousarray(de_arr).ravel(), out
    )
    return out.reshape(shape)
