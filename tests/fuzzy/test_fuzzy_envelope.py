"""The prefix-sum centroid (robofdc.fuzzy.envelope) against the engine's grid sums.

Ordered systems (the paper's two tables among them) take the prefix-sum path; the
grid path is the same engine with ``ordered`` forced to 0 and is itself checked
against scikit-fuzzy in ``test_fuzzy_engine.py``. The two must agree to rounding:
1e-12 of the output range here (measured about 2e-15).
"""

from __future__ import annotations

import numpy as np
import pytest

from robofdc.fuzzy import (FuzzySet, FuzzySystem, FuzzyVariable, evaluate, table1_anhvso,
                           table2_pd, triangle_partition)
from robofdc.fuzzy.envelope import is_ordered

TOL = 1e-12  # of the output range


def _grid_path(system: FuzzySystem):
    return system.compiled()._replace(ordered=np.array([0], dtype=np.int64))


def _inputs(system: FuzzySystem, rng: np.random.Generator, n: int):
    """Random inputs over 1.1 x the universes, plus the set peaks and their midpoints
    (where activations tie and cut points fall on grid points)."""
    (elo, ehi), (dlo, dhi) = system.e.universe, system.e_dot.universe
    e = rng.uniform(elo - 0.05 * (ehi - elo), ehi + 0.05 * (ehi - elo), n)
    de = rng.uniform(dlo - 0.05 * (dhi - dlo), dhi + 0.05 * (dhi - dlo), n)
    pe = np.linspace(elo, ehi, 2 * len(system.e.sets) - 1)
    pd = np.linspace(dlo, dhi, 2 * len(system.e_dot.sets) - 1)
    ge, gd = (a.ravel() for a in np.meshgrid(pe, pd, indexing="ij"))
    return np.concatenate([e, ge, 0.5 * ge]), np.concatenate([de, gd, 0.1 * gd])


def _assert_paths_agree(system: FuzzySystem, rng: np.random.Generator, n: int = 4000):
    e, de = _inputs(system, rng, n)
    fast = evaluate(system, e, de)
    grid = evaluate(_grid_path(system), e, de)
    lo, hi = system.out.universe
    np.testing.assert_allclose(fast, grid, rtol=0, atol=TOL * (hi - lo))


@pytest.mark.parametrize("factory", [table1_anhvso, table2_pd])
@pytest.mark.parametrize("n_points", [21, 201, 1001])
def test_paper_tables_take_the_prefix_sum_path_and_equal_the_grid(factory, n_points):
    system = factory(n_points=n_points)
    assert system.compiled().ordered[0] == 1
    _assert_paths_agree(system, np.random.default_rng(n_points))


def _ordered_candidate(rng: np.random.Generator) -> FuzzySystem:
    """Output sets that are ordered by construction: an uneven triangle partition
    (feet at the neighbouring peaks) or equal-width Gaussians; random rule table
    with empty cells; a random output grid."""
    lo, hi = -3.0, 5.0
    m = int(rng.integers(2, 7))
    if rng.random() < 0.5:
        peaks = np.sort(np.concatenate([[lo, hi], rng.uniform(lo, hi, m - 2)]))
        sets = tuple(FuzzySet(f"S{k}", "tri", (peaks[max(k - 1, 0)], peaks[k],
                                               peaks[min(k + 1, m - 1)])) for k in range(m))
    else:
        sigma = rng.uniform(0.2, 2.0)
        sets = tuple(FuzzySet(f"S{k}", "gauss", (c, sigma))
                     for k, c in enumerate(np.sort(rng.uniform(lo, hi, m))))
    e_var = FuzzyVariable("e", (-1.0, 1.0), triangle_partition((-1.0, 1.0), tuple("abcde")))
    d_var = FuzzyVariable("e_dot", (-2.0, 2.0), triangle_partition((-2.0, 2.0), tuple("abcd")))
    rules = rng.integers(-1, m, (5, 4))
    return FuzzySystem(e_var, d_var, FuzzyVariable("u", (lo, hi), sets), rules,
                       n_points=int(rng.choice([11, 101, 1001])))


def test_random_ordered_systems_equal_the_grid():
    rng = np.random.default_rng(11)
    for _ in range(12):
        system = _ordered_candidate(rng)
        assert system.compiled().ordered[0] == 1
        _assert_paths_agree(system, rng, n=1500)


def test_nested_sets_are_not_ordered_and_keep_the_grid_path():
    # a narrow set inside a wide one with the same centre: right of the peak the wide
    # one is above the narrow one on both sides, so no run structure "falling, flat,
    # rising" holds
    out = FuzzyVariable("u", (-1.0, 1.0), (FuzzySet("W", "gauss", (0.0, 0.8)),
                                           FuzzySet("N", "gauss", (0.1, 0.1))))
    system = FuzzySystem(
        FuzzyVariable("e", (-1.0, 1.0), triangle_partition((-1.0, 1.0), ("n", "p"))),
        FuzzyVariable("e_dot", (-1.0, 1.0), triangle_partition((-1.0, 1.0), ("n", "p"))),
        out, [[0, 1], [1, 0]], n_points=201)
    c = system.compiled()
    assert not is_ordered(c.out_mf, c.out_peak)
    assert c.ordered[0] == 0


def test_is_ordered_on_partitions():
    x = np.linspace(0.0, 1.0, 101)
    tri = lambda a, b, c: np.clip(np.minimum((x - a) / (b - a), (c - x) / (c - b)), 0, 1)  # noqa: E731
    mf = np.stack([tri(-0.5, 0.0, 0.5), tri(0.0, 0.5, 1.0), tri(0.5, 1.0, 1.5)])
    assert is_ordered(mf, np.argmax(mf, axis=1))
    # the right-hand set is above the left-hand one left of the latter's peak
    wide = np.stack([tri(0.2, 0.3, 0.4), tri(-1.0, 0.6, 2.0)])
    assert not is_ordered(wide, np.argmax(wide, axis=1))
