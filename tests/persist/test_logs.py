"""``robofdc diagnose --load-model M --input LOG``: window-by-window diagnosis of recordings,
and one-line refusals (exit 2, nothing written) of malformed logs."""

import itertools
from collections import Counter

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from robofdc.cli import main
from robofdc.faults import CLASSES
from robofdc.io import read_table

JOINTS = range(1, 7)
WINDOW, HOP, WARM = 20, 2, 100  # ticks at 1 kHz, from the tiny_toml fixture
MIN_STEPS = WARM + WINDOW


@pytest.fixture(scope="module")
def env(tmp_path_factory, cli_model):
    """A tiny saved model (``cli_model`` of conftest.py: ``robofdc diagnose --save-model``
    of ``tiny_toml``, seed 1) and a two-run simulated recording (actuator fault, joint 2)."""
    d = tmp_path_factory.mktemp("logs")
    assert cli_model["rc"] == 0
    model = cli_model["model"]
    sim = d / "sim.parquet"
    # recorded under the model's own conditions: the scaled nominal model of tiny_toml
    scaled = d / "scaled.toml"
    scaled.write_text('[model]\nsource = "scaled"\n')
    assert main(["simulate", "--config", str(scaled), "--duration", "0.6", "--fault",
                 "actuator", "--joint", "2", "--magnitude", "5", "--onset", "0.3", "--runs",
                 "2", "--seed", "3", "--out", str(sim)]) == 0
    cols, _ = read_table(sim)
    # The plain schema: t, q (measured), tau (measured), one run.
    one = cols["run"] == 0
    plain = {"t": cols["t"][one]}
    plain.update({f"q{j}": cols[f"y{j}"][one] for j in JOINTS})
    plain.update({f"tau{j}": cols[f"tau_meas{j}"][one] for j in JOINTS})
    return _Env(dir=d, model=model, sim=sim, cols=cols, plain=plain, count=itertools.count())


class _Env(dict):
    def __repr__(self):  # hypothesis prints the fixture with a failing example
        return "env"


def _write(path, cols):
    if path.suffix == ".csv":
        names = list(cols)
        data = np.column_stack([np.asarray(cols[n], dtype=float) for n in names]) \
            if names and len(cols[names[0]]) else np.zeros((0, len(names)))
        np.savetxt(path, data, delimiter=",", header=",".join(names), comments="", fmt="%.17g")
    else:
        pq.write_table(pa.table({k: pa.array(np.asarray(v)) for k, v in cols.items()}), path)
    return path


def _diagnose(env, log, *extra):
    out = env["dir"] / f"out{next(env['count'])}"
    rc = main(["diagnose", "--load-model", str(env["model"]), "--input", str(log),
               "--out", str(out), *extra])
    return rc, out


ONSET_S = 0.3  # of the simulated recording (actuator fault, 5 N*m, joint 2)


def test_simulate_output_is_classified_window_by_window(env, capsys):
    rc, out = _diagnose(env, env["sim"])
    assert rc == 0
    printed = capsys.readouterr().out
    assert printed.startswith("ANHVSO: normal")
    p, meta = read_table(out / "predictions.parquet")
    per_run = len(range(WARM, 600 - WINDOW + 1, HOP))
    assert p["run"].size == 2 * per_run
    assert set(p["observer"]) == {"ANHVSO"}  # the default
    assert set(p["class"]) <= set(CLASSES)
    np.testing.assert_array_equal(np.asarray(CLASSES)[p["class_index"]], p["class"])
    assert np.all((p["joint"] == 0) == (p["class_index"] == 0))
    assert np.all((p["joint"] >= 0) & (p["joint"] <= 6))
    np.testing.assert_allclose(p["t_start_s"][:3], [0.1, 0.102, 0.104], atol=1e-12)
    np.testing.assert_allclose(p["t_end_s"] - p["t_start_s"], 0.02, atol=1e-12)
    assert "joint_rule" in meta["robofdc.predictions"]
    csv = (out / "predictions.csv").read_text().splitlines()
    assert len(csv) == 1 + p["run"].size and csv[0].startswith('"run","observer"')
    # What the windows say, per run. The model is trained on onset windows of 5 N*m
    # actuator faults (tiny_toml's [fault]), the recording's size. Measured (seed 3, the
    # model of seed 1): in the windows from 10 ms before to 100 ms after the onset
    # (the onset windows it was trained on) joint 2 is named in 62-84 %, normal 6-31 %
    # (as an actuator fault 13-20 %: most are called another fault class); before the
    # onset 1 % or fewer name joint 2 as an actuator fault, 70-96 % are normal, all of
    # those ending by 0.2 s (two checkouts, one with a fresh numba cache: the tiny
    # model, its network fitted on one run, differs between them). Windows long after the onset are not what onset labels
    # train (docs/diagnosis.md, "Data-set design"): only counted. Thresholds keep a
    # margin for platform rounding.
    cls = np.asarray(p["class"])
    joint = np.asarray(p["joint"])
    act2 = (cls == "actuator") & (joint == 2)
    ts = np.asarray(p["t_start_s"])
    for r in (0, 1):
        run = np.asarray(p["run"]) == r
        after = run & (ts >= ONSET_S - 1e-9)
        before = run & (np.asarray(p["t_end_s"]) <= ONSET_S + 1e-9)
        early = run & (np.asarray(p["t_end_s"]) <= 0.2 + 1e-9)
        onset = run & (ts >= ONSET_S - 0.01 - 1e-9) & (ts < ONSET_S + 0.1 - 1e-9)
        assert after.sum() == 141 and before.sum() == 91 and early.sum() == 41
        assert onset.sum() == 55
        assert (joint[onset] == 2).mean() > 0.5, (r, (joint[onset] == 2).mean())
        assert (cls[onset] == "normal").mean() < 0.45, (r, (cls[onset] == "normal").mean())
        assert act2[before].mean() < 0.05, (r, act2[before].mean())
        assert (cls[before] == "normal").mean() > 0.6, (r, (cls[before] == "normal").mean())
        assert (cls[early] == "normal").mean() > 0.9, (r, (cls[early] == "normal").mean())


def test_plain_schema_csv_gives_the_same_predictions(env):
    """q*/tau* in a CSV == y*/tau_meas* of the simulate file it came from (run 0)."""
    rc, out_sim = _diagnose(env, env["sim"])
    assert rc == 0
    rc, out_csv = _diagnose(env, _write(env["dir"] / "plain.csv", env["plain"]))
    assert rc == 0
    a, _ = read_table(out_sim / "predictions.parquet")
    b, _ = read_table(out_csv / "predictions.parquet")
    first = a["run"] == 0
    np.testing.assert_array_equal(a["class_index"][first], b["class_index"])
    np.testing.assert_array_equal(a["joint"][first], b["joint"])
    np.testing.assert_array_equal(a["E_tau2"][first], b["E_tau2"])


def test_all_observers(env, capsys):
    rc, out = _diagnose(env, env["sim"], "--observer", "all")
    assert rc == 0
    p, _ = read_table(out / "predictions.parquet")
    assert list(dict.fromkeys(p["observer"])) == ["VSO", "HVSO", "NHVSO", "ANHVSO"]
    rc, out = _diagnose(env, env["sim"], "--observer", "KALMAN")
    assert rc == 2 and "--observer" in capsys.readouterr().err and not out.exists()


def _drop(c, name):
    c = dict(c)
    del c[name]
    return c


def _set(c, name, row, value):
    c = dict(c)
    a = np.array(c[name], dtype=float)
    a[row] = value
    c[name] = a
    return c


MALFORMED = {
    "missing torque column": (lambda c: _drop(c, "tau3"), "tau3"),
    "missing time": (lambda c: _drop(c, "t"), "time column t"),
    "NaN": (lambda c: _set(c, "q2", 200, np.nan), "row 200"),
    "inf": (lambda c: _set(c, "tau5", 7, np.inf), "tau5"),
    "non-monotonic time": (lambda c: _set(c, "t", 300, c["t"][298]), "strictly increasing"),
    "non-uniform sampling": (lambda c: _set(c, "t", slice(300, None), c["t"][300:] + 3e-4),
                             "uniform sampling"),
    "wrong rate": (lambda c: {**c, "t": 2 * c["t"]}, "1000 Hz"),
    "seven joints": (lambda c: {**c, "q7": c["q1"], "tau7": c["tau1"]}, "q7"),
    "five joints": (lambda c: _drop(_drop(c, "q6"), "tau6"), "q6"),
    "too short": (lambda c: {k: v[:MIN_STEPS - 1] for k, v in c.items()}, "at least 120"),
    "empty": (lambda c: {k: v[:0] for k, v in c.items()}, "0 samples"),
    "non-integer run": (lambda c: {**c, "run": np.full(c["t"].size, 0.5)}, "integer run"),
}


@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
@pytest.mark.parametrize("case", list(MALFORMED))
def test_malformed_log_one_line_exit_2_nothing_written(env, capsys, case, suffix):
    make, words = MALFORMED[case]
    log = _write(env["dir"] / f"bad{next(env['count'])}{suffix}", make(env["plain"]))
    rc, out = _diagnose(env, log)
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.count("\n") == 1 and err.startswith("robofdc: error: --input: "), err
    assert words in err, err
    assert not out.exists()


def test_a_recording_of_another_robot_is_refused(env, capsys):
    # a Panda recording (7 joints) against the PUMA 560 model the fixture saved
    import json
    import zipfile
    with zipfile.ZipFile(env["model"]) as zf:
        manifest = json.loads(zf.read("manifest.json"))
    assert manifest["robot"] == "puma560" and manifest["n_joints"] == 6
    assert len(manifest["features"]) == 12
    log = env["dir"] / "panda.parquet"
    assert main(["simulate", "--robot", "panda", "--duration", "0.2", "--out", str(log)]) == 0
    capsys.readouterr()
    rc, out = _diagnose(env, log)
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1, err
    assert err.startswith("robofdc: error: --input: expected joint columns numbered 1..6 "
                          "(the model's joints)"), err
    assert not out.exists()


def test_unreadable_inputs(env, capsys):
    for log, words in ((env["dir"] / "nope.parquet", "existing log"),
                       (env["dir"] / "log.txt", "ending in .parquet or .csv")):
        rc, out = _diagnose(env, log)
        err = capsys.readouterr().err
        assert rc == 2 and err.count("\n") == 1 and words in err, err
    junk = env["dir"] / "junk.parquet"
    junk.write_bytes(b"PAR1 this is not parquet")
    rc, out = _diagnose(env, junk)
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "readable Parquet" in err, err
    text = env["dir"] / "text.csv"
    text.write_text("t,q1\nzero,one\n")
    rc, _ = _diagnose(env, text)
    assert rc == 2 and capsys.readouterr().err.count("\n") == 1


def test_flag_combinations_are_checked(env, capsys):
    rc = main(["diagnose", "--input", str(env["sim"])])
    assert rc == 2 and "--load-model" in capsys.readouterr().err
    rc = main(["diagnose", "--load-model", str(env["model"])])
    assert rc == 2 and "--input" in capsys.readouterr().err
    rc = main(["diagnose", "--load-model", str(env["model"]), "--input", str(env["sim"]),
               "--seed", "3"])
    assert rc == 2 and "--seed" in capsys.readouterr().err


# --- property: random malformed logs never give a traceback or a half-written output ---

DEFECTS = ("drop", "nonfinite", "repeat_time", "jitter", "rate", "extra_joint", "truncate",
           "text")


@st.composite
def malformed_logs(draw):
    kinds = draw(st.lists(st.sampled_from(DEFECTS), min_size=1, max_size=3, unique=True))
    n = 600
    names = ["t"] + [f"q{j}" for j in JOINTS] + [f"tau{j}" for j in JOINTS]
    ops = []
    for kind in kinds:
        if kind == "drop":
            ops.append((kind, draw(st.sampled_from(names))))
        elif kind == "nonfinite":
            ops.append((kind, draw(st.sampled_from(names)), draw(st.integers(0, n - 1)),
                        draw(st.sampled_from([np.nan, np.inf, -np.inf]))))
        elif kind in ("repeat_time", "jitter"):
            ops.append((kind, draw(st.integers(1, n - 1)),
                        draw(st.floats(0.002, 0.9))))
        elif kind == "rate":
            ops.append((kind, draw(st.sampled_from([0.5, 0.9, 1.01, 2.0, 10.0]))))
        elif kind == "extra_joint":
            ops.append((kind, draw(st.integers(7, 12))))
        elif kind == "truncate":
            ops.append((kind, draw(st.integers(0, MIN_STEPS - 1))))
        else:
            ops.append((kind, draw(st.sampled_from(names))))
    return ops, draw(st.sampled_from([".parquet", ".csv"]))


def _apply(plain, ops):
    c = {k: np.array(v, dtype=float) for k, v in plain.items()}
    text = {}
    for op in ops:
        kind = op[0]
        if kind == "drop":
            c.pop(op[1], None)
        elif kind == "nonfinite" and op[1] in c and op[2] < len(c[op[1]]):
            c[op[1]][op[2]] = op[3]
        elif kind == "repeat_time" and "t" in c and op[1] < len(c["t"]):
            c["t"][op[1]] = c["t"][op[1] - 1] - op[2] * 1e-3  # at or before its predecessor
        elif kind == "jitter" and "t" in c and op[1] < len(c["t"]):
            c["t"][op[1]:] += op[2] * 1e-3  # one interval off by 0.2 .. 90 % of dt
        elif kind == "rate" and "t" in c:
            c["t"] = c["t"] * op[1]
        elif kind == "extra_joint":
            c[f"q{op[1]}"] = np.zeros(len(next(iter(c.values()))) if c else 0)
        elif kind == "truncate":
            c = {k: v[:op[1]] for k, v in c.items()}
        elif kind == "text" and op[1] in c:
            text[op[1]] = True  # written as strings
    return c, text


def _changed(plain, cols, text):
    """True when the ops left a defect. The first op always applies to the intact log
    (every column present, 600 rows), so every example is a real mutation; later ops
    may find their column dropped or their row truncated away."""
    if text or set(cols) != set(plain) or len(cols["t"]) != len(plain["t"]):
        return True
    return any(not np.array_equal(cols[k], plain[k], equal_nan=True) for k in cols)


def _refused_cleanly(env, capsys, ops, suffix):
    cols, text = _apply(env["plain"], ops)
    assert _changed(env["plain"], cols, text), ops
    path = env["dir"] / f"h{next(env['count'])}{suffix}"
    if text:
        table = {k: (["x"] * len(v) if k in text else v) for k, v in cols.items()}
        if suffix == ".csv":
            import pyarrow.csv as pcsv
            pcsv.write_csv(pa.table({k: pa.array(list(v)) for k, v in table.items()}), path)
        else:
            pq.write_table(pa.table({k: pa.array(list(v)) for k, v in table.items()}), path)
    else:
        _write(path, cols)
    capsys.readouterr()
    rc, out = _diagnose(env, path)
    err = capsys.readouterr().err
    assert rc == 2, (ops, err)
    assert err.count("\n") == 1 and err.startswith("robofdc: error: --input"), (ops, err)
    assert "Traceback" not in err
    assert not out.exists()
    assert not [p for p in env["dir"].iterdir() if p.name.endswith(".tmp")]


N_EXAMPLES = 30


def test_random_malformed_logs_are_refused_cleanly(env, capsys):
    seen = Counter()

    @settings(max_examples=N_EXAMPLES, deadline=None,
              suppress_health_check=[HealthCheck.too_slow])
    @given(case=malformed_logs())
    def check(case):
        ops, suffix = case
        _refused_cleanly(env, capsys, ops, suffix)
        seen.update(op[0] for op in ops)
        seen["examples"] += 1
        seen[suffix] += 1

    check()
    # every example was a mutated log that went through the refusal path; all defect
    # kinds and both formats were drawn (measured: each kind 4-13 times, 9 CSV and 21
    # Parquet files in 30 examples)
    assert seen["examples"] >= N_EXAMPLES - 5, seen  # hypothesis may stop a few short
    assert all(seen[k] >= 2 for k in DEFECTS), seen
    assert seen[".csv"] >= 5 and seen[".parquet"] >= 5, seen
