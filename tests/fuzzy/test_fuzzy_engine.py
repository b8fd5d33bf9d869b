"""Tests of the Mamdani engine and the paper's rule tables (robofdc.fuzzy).

Reference: scikit-fuzzy's ``ControlSystem`` / ``ControlSystemSimulation`` built from
the same universes, sets, rules and output grid (``robofdc.fuzzy.system.to_skfuzzy``).
Both compute the centroid of the same piecewise-linear aggregated set, so they differ
by floating-point rounding only (about 1e-15 of the output range measured); the
tolerance asked of the engine is 1e-6 of the output range, and the tests assert
``TOL_REL = 1e-9`` of it, which keeps room for summation-order effects on other
platforms while failing for any real difference: centroid on the plain grid without
scikit-fuzzy's inserted cut points is off by 3e-6 (Table 2, 1001 points) to 5e-3
(21 points) of the range.
"""

from __future__ import annotations

from pathlib import Path

import numba
import numpy as np
import pytest

from robofdc.errors import ConfigError
from robofdc.fuzzy import (
    CompiledFuzzy,
    FuzzySet,
    FuzzySystem,
    FuzzyVariable,
    evaluate,
    evaluate_batch,
    evaluate_scalar,
    table1_anhvso,
    table2_pd,
    triangle_partition,
)
from robofdc.fuzzy.engine import sample_membership
from robofdc.fuzzy.tables import (
    SEVEN_LABELS,
    TABLE1_OUT_LABELS,
    TABLE1_PRINTED,
    TABLE1_RULES,
    TABLE2_PRINTED,
    TABLE2_PRINTED_HEADERS,
    TABLE2_RULES,
    rules_from_labels,
)
from robofdc.fuzzy.system import to_skfuzzy


def _ctrl():
    """``skfuzzy.control``, the reference (needs networkx as well). Both are declared
    test dependencies: imported per test, so that a missing or broken install fails
    the comparisons (and only them) instead of skipping them."""
    from skfuzzy import control

    return control


# scikit-fuzzy 0.5 calls np.maximum(a, b, out) positionally, deprecated in NumPy 2.
pytestmark = pytest.mark.filterwarnings(
    "ignore:Passing more than 2 positional arguments to np.maximum:DeprecationWarning"
)

TOL_REL = 1e-9  # of the output range; see the module docstring
FACTORIES = {"table1": table1_anhvso, "table2": table2_pd}


def _range(system: FuzzySystem) -> float:
    lo, hi = system.out.universe
    return hi - lo


def _grid(system: FuzzySystem, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """15 x 15 inputs: 13 evenly spaced values per input (edges, the 7 set peaks and
    the midpoints between them) plus 2 random interior values."""
    rng = np.random.default_rng(seed)
    axes = []
    for lo, hi in (system.e.universe, system.e_dot.universe):
        axes.append(np.concatenate([np.linspace(lo, hi, 13), rng.uniform(lo, hi, 2)]))
    return np.meshgrid(*axes, indexing="ij")


def _skfuzzy(system: FuzzySystem, e: np.ndarray, e_dot: np.ndarray) -> np.ndarray:
    """scikit-fuzzy's result, array mode (one defuzzification per element, the same
    code path as scalar mode, without its per-call bookkeeping)."""
    sim = _ctrl().ControlSystemSimulation(to_skfuzzy(system))
    sim.input["e"] = np.asarray(e, dtype=float).ravel()
    sim.input["e_dot"] = np.asarray(e_dot, dtype=float).ravel()
    sim.compute()
    return np.asarray(sim.output["out"]).reshape(np.shape(e))


# --------------------------------------------------------------------------------------
# Against scikit-fuzzy
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(FACTORIES))
def test_matches_skfuzzy_on_grid(name):
    system = FACTORIES[name]()
    e, e_dot = _grid(system, seed=1)
    ours = evaluate(system, e, e_dot)
    ref = _skfuzzy(system, e, e_dot)
    np.testing.assert_allclose(ours, ref, rtol=0, atol=TOL_REL * _range(system))


@pytest.mark.parametrize("name", sorted(FACTORIES))
def test_matches_skfuzzy_on_coarse_output_grid(name):
    # 21 output points: the cut points scikit-fuzzy inserts change the centroid by up
    # to 5e-3 of the range here, so this pins the engine to its exact numerics.
    system = FACTORIES[name](n_points=21)
    rng = np.random.default_rng(2)
    e = rng.uniform(*system.e.universe, 80)
    e_dot = rng.uniform(*system.e_dot.universe, 80)
    np.testing.assert_allclose(
        evaluate(system, e, e_dot),
        _skfuzzy(system, e, e_dot),
        rtol=0,
        atol=TOL_REL * _range(system),
    )


def test_skfuzzy_scalar_mode_agrees():
    # A few evaluations through scikit-fuzzy's scalar path (the one the benchmark times).
    system = table2_pd()
    sim = _ctrl().ControlSystemSimulation(to_skfuzzy(system))
    rng = np.random.default_rng(3)
    for e, e_dot in zip(rng.uniform(-0.3, 0.3, 4), rng.uniform(-1.8, 1.8, 4)):
        sim.input["e"] = float(e)
        sim.input["e_dot"] = float(e_dot)
        sim.compute()
        assert (
            abs(evaluate_scalar(system.compiled(), e, e_dot) - sim.output["out"]) <= TOL_REL * 36.0
        )


def _random_system(rng: np.random.Generator) -> FuzzySystem:
    """Random output sets (triangles, shoulders, Gaussians), coarse or fine output
    grid, and a rule table with empty cells; input triangles with vertices on the
    601-point reference grid."""
    lo, hi = np.sort(rng.uniform(-10.0, 10.0, 2))
    width = hi - lo
    sets = []
    for k in range(int(rng.integers(2, 6))):
        if k % 2 == 0:
            b = rng.uniform(lo, hi)
            a = b if rng.random() < 0.3 else b - rng.uniform(0.05, 1.0) * width
            sets.append(FuzzySet(f"S{k}", "tri", (a, b, b + rng.uniform(0.05, 1.0) * width)))
        else:
            sets.append(
                FuzzySet(f"S{k}", "gauss", (rng.uniform(lo, hi), rng.uniform(0.05, 0.5) * width))
            )
    e_var = FuzzyVariable("e", (-1.0, 1.0), triangle_partition((-1.0, 1.0), tuple("abcde")))
    d_var = FuzzyVariable("e_dot", (-2.0, 2.0), triangle_partition((-2.0, 2.0), tuple("abcd")))
    rules = rng.integers(-1, len(sets), (5, 4))
    n_points = int(rng.choice([41, 101, 333]))
    return FuzzySystem(
        e_var, d_var, FuzzyVariable("u", (lo, hi), tuple(sets)), rules, n_points=n_points
    )


def test_random_systems_match_skfuzzy():
    rng = np.random.default_rng(6)
    n_compared = 0
    for _ in range(5):
        system = _random_system(rng)
        sim = _ctrl().ControlSystemSimulation(to_skfuzzy(system))
        e, e_dot = rng.uniform(-1.0, 1.0, 12), rng.uniform(-2.0, 2.0, 12)
        ours = evaluate(system, e, e_dot)
        for k in range(12):
            sim.input["e"] = float(e[k])
            sim.input["e_dot"] = float(e_dot[k])
            sim.compute()
            if "out" not in sim.output:  # nothing fired: scikit-fuzzy gives no output
                assert ours[k] == 0.5 * sum(system.out.universe)
                continue
            assert abs(ours[k] - sim.output["out"]) <= TOL_REL * _range(system)
            n_compared += 1
    assert n_compared >= 40


def _outside(system: FuzzySystem) -> tuple[np.ndarray, np.ndarray]:
    (elo, ehi), (dlo, dhi) = system.e.universe, system.e_dot.universe
    return np.array([elo - 1.0, ehi + 5.0, 0.5 * elo, elo - 1e3]), np.array(
        [0.3 * dhi, dlo - 2.0, dhi + 1.0, dhi + 1e3]
    )


@pytest.mark.parametrize("name", sorted(FACTORIES))
def test_outside_universe_clamps_to_edge(name):
    system = FACTORIES[name]()
    e, e_dot = _outside(system)
    edge = evaluate(system, np.clip(e, *system.e.universe), np.clip(e_dot, *system.e_dot.universe))
    np.testing.assert_array_equal(evaluate(system, e, e_dot), edge)


@pytest.mark.parametrize("name", sorted(FACTORIES))
def test_outside_universe_matches_skfuzzy_clip_to_bounds(name):
    system = FACTORIES[name]()
    e, e_dot = _outside(system)
    np.testing.assert_allclose(
        evaluate(system, e, e_dot),
        _skfuzzy(system, e, e_dot),
        rtol=0,
        atol=TOL_REL * _range(system),
    )


def test_gaussian_inputs_match_skfuzzy_at_its_grid_points():
    # The engine evaluates Gaussian input sets in closed form, scikit-fuzzy
    # interpolates their samples: the two agree exactly at its input grid points.
    e_var = FuzzyVariable(
        "e",
        (-1.0, 1.0),
        tuple(FuzzySet(n, "gauss", (c, 0.4)) for n, c in zip("NZP", (-1.0, 0.0, 1.0))),
    )
    d_var = FuzzyVariable("e_dot", (-2.0, 2.0), triangle_partition((-2.0, 2.0), ("N", "Z", "P")))
    out = FuzzyVariable("u", (-5.0, 5.0), triangle_partition((-5.0, 5.0), ("N", "Z", "P")))
    system = FuzzySystem(e_var, d_var, out, [[2, 2, 1], [2, 1, 0], [1, 0, 0]], n_points=201)
    grid = np.linspace(-1.0, 1.0, 601)
    e = grid[[0, 37, 150, 300, 433, 600]]
    e_dot = np.array([-2.0, -0.7, 0.0, 0.35, 1.1, 2.0])
    ref = _skfuzzy(system, e, e_dot)
    np.testing.assert_allclose(evaluate(system, e, e_dot), ref, rtol=0, atol=TOL_REL * 10.0)


# --------------------------------------------------------------------------------------
# Equivalences and identities
# --------------------------------------------------------------------------------------


@numba.njit
def _kernel_scalar(fz, e, e_dot):
    out = np.empty(e.shape[0])
    for n in range(e.shape[0]):
        out[n] = evaluate_scalar(fz, e[n], e_dot[n])
    return out


@numba.njit
def _kernel_batch(fz, e, e_dot):
    out = np.empty(e.shape[0])
    evaluate_batch(fz, e, e_dot, out)
    return out


@pytest.mark.parametrize("name", sorted(FACTORIES))
def test_array_call_equals_loop_of_scalar_calls(name):
    system = FACTORIES[name]()
    fz = system.compiled()
    rng = np.random.default_rng(4)
    # Slightly wider than the universes so that clamping is exercised too.
    e = rng.uniform(-1.2, 1.2, (3, 4)) * system.e.universe[1]
    e_dot = rng.uniform(-1.2, 1.2, (3, 4)) * system.e_dot.universe[1]
    loop = np.array(
        [[evaluate_scalar(fz, e[i, j], e_dot[i, j]) for j in range(4)] for i in range(3)]
    )
    # Same kernel compiled in different call contexts: LLVM may reassociate the
    # vectorised sums differently, so allow rounding.
    tol = 1e-12 * _range(system)
    np.testing.assert_allclose(evaluate(system, e, e_dot), loop, rtol=0, atol=tol)
    np.testing.assert_allclose(
        _kernel_scalar(fz, e.ravel(), e_dot.ravel()), loop.ravel(), rtol=0, atol=tol
    )
    np.testing.assert_allclose(
        _kernel_batch(fz, e.ravel(), e_dot.ravel()), loop.ravel(), rtol=0, atol=tol
    )


@pytest.mark.parametrize("shape", [(), (5,), (3, 4)])
def test_shapes_are_preserved(shape):
    system = table2_pd()
    rng = np.random.default_rng(5)
    e = rng.uniform(-0.3, 0.3, shape)
    e_dot = rng.uniform(-1.8, 1.8, shape)
    out = evaluate(system, e, e_dot)
    assert isinstance(out, np.ndarray) and out.shape == shape and out.dtype == np.float64
    assert evaluate(system, e.tolist() if shape else float(e), e_dot).shape == shape


def test_inputs_broadcast():
    system = table2_pd()
    e = np.linspace(-0.3, 0.3, 3)[:, None]
    e_dot = np.linspace(-1.8, 1.8, 4)
    out = evaluate(system, e, e_dot)
    assert out.shape == (3, 4)
    np.testing.assert_array_equal(
        out, evaluate(system, np.repeat(e, 4, axis=1), np.tile(e_dot, (3, 1)))
    )
    with pytest.raises(ConfigError):
        evaluate(system, np.zeros(3), np.zeros(4))


def test_table2_is_antisymmetric():
    # Symmetric sets and the rule base sat(-(i + j)) give u(-e, -e_dot) = -u(e, e_dot)
    # and u(0, 0) = 0; rounding tolerance. (u is not monotone: where two rules with
    # the same consequent fire, max-accumulation clips it at max(t, 1 - t), which
    # ripples between set peaks, by up to 0.33 N*m along the saturated edges.)
    system = table2_pd()
    e, e_dot = np.meshgrid(np.linspace(-0.35, 0.35, 29), np.linspace(-2.0, 2.0, 31), indexing="ij")
    u = evaluate(system, e, e_dot)
    tol = 1e-12 * _range(system)
    np.testing.assert_allclose(u, -evaluate(system, -e, -e_dot), rtol=0, atol=tol)
    assert abs(float(evaluate(system, 0.0, 0.0))) <= tol
    # Where every firing rule says "positive" (i + j < 0 for all firing cells, set
    # indices i, j within 1 of the clamped e / 0.1, e_dot / 0.6), u > 0.
    index_sum = np.clip(e, -0.3, 0.3) / 0.1 + np.clip(e_dot, -1.8, 1.8) / 0.6
    assert np.count_nonzero(index_sum < -2.0) > 100 and np.all(u[index_sum < -2.0] > 0.0)


def test_table1_output_stays_in_universe_and_follows_table():
    system = table1_anhvso()
    e, e_dot = np.meshgrid(np.linspace(-0.6, 0.6, 25), np.linspace(-1.5, 1.5, 25), indexing="ij")
    ups = evaluate(system, e, e_dot)
    assert np.all((ups > 0.15) & (ups < 3.0))
    # Corner rules: (NeH, NeH) -> PoB, (PoH, PoH) -> PoS, (Ze, Ze) -> PoM.
    assert ups[0, 0] > ups[12, 12] > ups[-1, -1]
    np.testing.assert_allclose(float(evaluate(system, 0.0, 0.0)), 1.575, rtol=0, atol=1e-12)


def test_no_rule_fires_gives_midpoint_and_nan_propagates():
    var = FuzzyVariable("e", (-1.0, 1.0), triangle_partition((-1.0, 1.0), ("N", "Z", "P")))
    out = FuzzyVariable("u", (2.0, 6.0), triangle_partition((2.0, 6.0), ("L", "H")))
    system = FuzzySystem(var, var, out, [[-1, -1, -1], [-1, 1, -1], [-1, -1, -1]], n_points=101)
    # At e = e_dot = -1 only (N, N) fires, and it has no rule.
    assert float(evaluate(system, -1.0, -1.0)) == 4.0
    assert float(evaluate(system, 0.0, 0.0)) > 4.0  # (Z, Z) -> H fires alone
    assert np.isnan(evaluate(system, np.nan, 0.0)) and np.isnan(
        evaluate_scalar(system.compiled(), 0.0, np.nan)
    )


def test_compiled_arrays():
    system = table1_anhvso(n_points=301)
    fz = system.compiled()
    assert isinstance(fz, CompiledFuzzy) and system.compiled() is fz and fz.n_points == 301
    for name, a in fz._asdict().items():
        assert a.dtype in (np.float64, np.int64), name
        assert not a.flags.writeable, name
    assert fz.out_mf.shape == (3, 301) and fz.rules.shape == (7, 7)
    np.testing.assert_array_equal(fz.out_x, np.linspace(0.15, 3.0, 301))


# --------------------------------------------------------------------------------------
# The paper's tables
# --------------------------------------------------------------------------------------


def _sat_minus_sum() -> np.ndarray:
    idx = np.arange(-3, 4)
    return np.clip(-(idx[:, None] + idx[None, :]), -3, 3) + 3  # index into SEVEN_LABELS


def test_table2_reading_is_the_diagonal_rule_base():
    expected = _sat_minus_sum()
    np.testing.assert_array_equal(rules_from_labels(TABLE2_RULES, SEVEN_LABELS), expected)
    np.testing.assert_array_equal(table2_pd().rules_array, expected)


def test_table2_printed_with_headers_reordered_is_the_diagonal_rule_base():
    # Headers printed NeH..Ze, PoH, PoM, PoL: read each row and column by its position
    # in the order NeH..PoH, and "PeL" as NeL.
    order = [TABLE2_PRINTED_HEADERS.index(h) for h in SEVEN_LABELS]  # literal reading
    literal = np.array([[TABLE2_PRINTED[r][c] for c in order] for r in order])
    assert set(literal.ravel()) - set(SEVEN_LABELS) == {"PeL"}
    read = [["NeL" if c == "PeL" else c for c in row] for row in TABLE2_PRINTED]
    np.testing.assert_array_equal(rules_from_labels(read, SEVEN_LABELS), _sat_minus_sum())
    # Taken literally (rows and columns placed by their printed labels) the table is
    # not monotone: its first row would read PoH PoH PoH PoH Ze PoL PoM.
    literal_idx = rules_from_labels(
        [["NeL" if c == "PeL" else c for c in row] for row in literal], SEVEN_LABELS
    )
    assert list(literal[0]) == ["PoH", "PoH", "PoH", "PoH", "Ze", "PoL", "PoM"]
    assert np.any(np.diff(literal_idx, axis=1) > 0)


_PAPER = Path(__file__).resolve().parents[3] / "shared" / "paper" / "svm-anhvso-fdc-puma.txt"


def _paper_table(title: str) -> tuple[list[str], list[list[str]]]:
    """Column headers and 7 x 7 cells of a table in the paper's text: a title line
    containing ``title``, a header line, 7 rows, tab-separated."""
    lines = _PAPER.read_text(encoding="utf-8").splitlines()
    start = next(i for i, line in enumerate(lines) if title in line)

    def cells(line: str) -> list[str]:
        return [c for c in line.split("\t") if c][-7:]

    return cells(lines[start + 1]), [cells(row) for row in lines[start + 2 : start + 9]]


@pytest.mark.skipif(not _PAPER.exists(), reason="paper text (shared/paper) not beside the repo")
def test_tables_as_printed_match_the_paper_text():
    headers, cells = _paper_table("Change of Error")
    assert [
        h.translate(str.maketrans({"\u0420": "P", "\u043e": "o", "\u041d": "H"})) for h in headers
    ] == list(SEVEN_LABELS)
    assert tuple(map(tuple, cells)) == TABLE1_PRINTED
    headers, cells = _paper_table("Differential of the Error")
    assert tuple(headers) == TABLE2_PRINTED_HEADERS
    assert tuple(map(tuple, cells)) == TABLE2_PRINTED


def test_table1_as_printed():
    cyrillic = {c for row in TABLE1_PRINTED for c in row if not c.isascii()}
    assert cyrillic == {"\u0420\u043e\u0412"}  # "PoB" typeset in Cyrillic
    rules = rules_from_labels(TABLE1_RULES, TABLE1_OUT_LABELS)
    np.testing.assert_array_equal(table1_anhvso().rules_array, rules)
    pos, pom, pob = range(3)
    assert rules[0, 0] == pob  # Eq. 19: if e is NeH and e_dot is NeH then Upsilon is PoB
    assert rules[6, 6] == pos and rules[3, 3] == pom
    assert list(rules[0]) == [pob, pob, pob, pob, pob, pom, pos]
    assert list(rules[:, 0]) == [pob, pob, pob, pob, pob, pom, pom]
    # As printed, the table never increases along a row or down a column.
    assert np.all(np.diff(rules, axis=0) <= 0) and np.all(np.diff(rules, axis=1) <= 0)


def test_table_definitions():
    t1, t2 = table1_anhvso(), table2_pd()
    assert (t1.e.universe, t1.e_dot.universe, t1.out.universe) == (
        (-0.6, 0.6),
        (-1.5, 1.5),
        (0.15, 3.0),
    )
    assert (t2.e.universe, t2.e_dot.universe, t2.out.universe) == (
        (-0.3, 0.3),
        (-1.8, 1.8),
        (-18.0, 18.0),
    )
    assert t1.e.labels == t1.e_dot.labels == t2.e.labels == t2.out.labels == SEVEN_LABELS
    assert t1.out.labels == TABLE1_OUT_LABELS and all(s.shape == "gauss" for s in t1.out.sets)
    assert [s.centre for s in t1.out.sets] == [0.15, 1.575, 3.0]
    np.testing.assert_allclose([s.centre for s in t2.out.sets], np.linspace(-18, 18, 7), atol=1e-12)
    # The input triangles form a partition: memberships sum to 1 across the universe.
    x = np.linspace(-0.3, 0.3, 97)
    mu = np.array([sample_membership(s.shape, s.params, x) for s in t2.e.sets])
    np.testing.assert_allclose(mu.sum(axis=0), 1.0, rtol=0, atol=1e-12)


# --------------------------------------------------------------------------------------
# Construction errors
# --------------------------------------------------------------------------------------

_VAR = FuzzyVariable("e", (-1.0, 1.0), triangle_partition((-1.0, 1.0), ("N", "Z", "P")))


@pytest.mark.parametrize(
    ("build", "needle"),
    [
        (lambda: FuzzySet("A", "trap", (0, 1, 2)), "A.shape"),
        (lambda: FuzzySet("A", "tri", (0, 2, 1)), "A.params"),
        (lambda: FuzzySet("A", "tri", (1, 1, 1)), "A.params"),
        (lambda: FuzzySet("A", "tri", (0, 1)), "A.params"),
        (lambda: FuzzySet("A", "tri", (0, float("nan"), 1)), "A.params"),
        (lambda: FuzzySet("A", "gauss", (0.0, 0.0)), "A.params"),
        (lambda: FuzzySet("", "gauss", (0.0, 1.0)), "FuzzySet.name"),
        (lambda: FuzzyVariable("v", (1.0, -1.0), _VAR.sets), "v.universe"),
        (lambda: FuzzyVariable("v", (0.0, float("inf")), _VAR.sets), "v.universe"),
        (lambda: FuzzyVariable("v", (0.0, 1.0, 2.0), _VAR.sets), "v.universe"),
        (lambda: FuzzyVariable("v", (-1.0, 1.0), ()), "v.sets"),
        (lambda: FuzzyVariable("v", (-1.0, 1.0), _VAR.sets[:1] * 2), "v.sets"),
        (lambda: FuzzyVariable("v", (-0.5, 0.5), _VAR.sets), "v.N"),
        (lambda: FuzzySystem(_VAR, _VAR, _VAR, np.zeros((3, 2), int)), "fuzzy.rules"),
        (lambda: FuzzySystem(_VAR, _VAR, _VAR, np.full((3, 3), 3)), "fuzzy.rules[0][0]"),
        (lambda: FuzzySystem(_VAR, _VAR, _VAR, np.full((3, 3), -2)), "fuzzy.rules[0][0]"),
        (lambda: FuzzySystem(_VAR, _VAR, _VAR, np.full((3, 3), 0.5)), "fuzzy.rules"),
        (lambda: FuzzySystem(_VAR, _VAR, _VAR, [["Z"] * 3] * 3), "fuzzy.rules"),
        (lambda: FuzzySystem(_VAR, _VAR, _VAR, [[0, 1], [0]]), "fuzzy.rules"),
        (
            lambda: FuzzySystem(_VAR, _VAR, _VAR, np.zeros((3, 3), int), n_points=1),
            "fuzzy.n_points",
        ),
        (
            lambda: FuzzySystem(_VAR, _VAR, _VAR, np.zeros((3, 3), int), n_points=2.5),
            "fuzzy.n_points",
        ),
        (lambda: FuzzySystem(_VAR, "e", _VAR, np.zeros((3, 3), int)), "fuzzy.e_dot"),
        (lambda: rules_from_labels([["N", "Q"]], ("N", "Z")), "rules[0][1]"),
        (lambda: evaluate(object(), 0.0, 0.0), "system"),
        (lambda: table2_pd(n_points=0), "table2_pd.n_points"),
    ],
)
def test_bad_construction_raises_one_line_config_error(build, needle):
    with pytest.raises(ConfigError) as info:
        build()
    message = str(info.value)
    assert "\n" not in message and message.startswith(needle + ":") and "expected" in message


def test_output_set_missing_from_grid_is_refused():
    narrow = FuzzyVariable(
        "u",
        (0.0, 1.0),
        (FuzzySet("A", "tri", (0.0, 0.0, 1.0)), FuzzySet("B", "tri", (0.51, 0.52, 0.53))),
    )
    with pytest.raises(ConfigError, match="n_points"):
        FuzzySystem(_VAR, _VAR, narrow, np.zeros((3, 3), int), n_points=3)
