"""Property: bad campaign configurations end in exit code 2, one stderr line, no files.

Every input is invalid by construction (one bad value planted in a valid document, or
random text, which never holds the required ``[sweep]`` table with valid keys), so no
campaign is ever started. Runs through ``robofdc.cli.main`` exactly as the shell does.
"""

import contextlib
import io
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from robofdc.cli import main

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "campaign-small.toml"

VALID = {"simulation": {"duration_s": 1.2},
         "diagnosis": {"warmup_s": 0.4, "window_s": 0.1, "onset_min_s": 0.5, "onset_max_s": 0.9},
         "fault": {"onset_s": 0.7},
         "campaign": {"design": "grid", "runs_per_point": 1},
         "sweep": {"noise_position_deg": [0.001, 0.002]}}


def _fmt(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, float):
        return {float("inf"): "inf", float("-inf"): "-inf"}.get(v, "nan" if v != v else repr(v))
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_fmt(x)}" for k, x in v.items()) + "}"
    return str(v)


def _toml(doc):
    out = []
    for sec, table in doc.items():
        out.append(f"[{sec}]")
        out += [f'"{k}" = {_fmt(v)}' for k, v in table.items()]
    return "\n".join(out) + "\n"


def _run(text: str):
    with tempfile.TemporaryDirectory() as d:
        cfg = Path(d) / "c.toml"
        cfg.write_text(text, encoding="utf-8", errors="surrogatepass")
        out = Path(d) / "out"
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            rc = main(["campaign", str(cfg), "--out", str(out)])
        return rc, err.getvalue(), out.exists()


def _check(rc, err, created):
    assert rc == 2
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("robofdc: error: "), err
    assert "Traceback" not in err
    assert not created


text_values = st.text(max_size=8)
bad_numbers = st.one_of(st.floats(max_value=-1e-9, allow_nan=False, allow_infinity=False),
                        st.floats(min_value=1e7, allow_infinity=False),
                        st.just(float("nan")), st.just(float("inf")))
junk = st.one_of(text_values, st.booleans(), st.lists(st.integers(), max_size=3),
                 st.dictionaries(st.sampled_from(["low", "high", "x"]), st.integers(),
                                 max_size=2))


@st.composite
def bad_documents(draw):
    doc = {k: dict(v) for k, v in VALID.items()}
    where = draw(st.sampled_from(["sweep_value", "sweep_key", "campaign", "section",
                                  "noise", "joint"]))
    if where == "sweep_value":
        key = draw(st.sampled_from(["noise_position_deg", "noise_torque_Nm", "fault_scale",
                                    "onset_s", "mass_scale"]))
        doc["sweep"][key] = [draw(st.one_of(bad_numbers, text_values))]
    elif where == "sweep_key":
        doc["sweep"][draw(st.text(min_size=1, max_size=10).filter(
            lambda s: s not in {"noise_position_deg", "noise_torque_Nm", "fault_kind",
                                "fault_joint", "fault_scale", "actuator_Nm", "sensor_deg",
                                "onset_s", "mass_scale", "inertia_scale"}))] = [1.0]
    elif where == "campaign":
        key = draw(st.sampled_from(["design", "runs_per_point", "seed", "detector_quantile",
                                    "calibration_runs", "nn", "classifier"]))
        bad = {"design": st.text(max_size=6).filter(lambda s: s not in ("grid", "random")),
               "runs_per_point": st.one_of(st.integers(max_value=0), text_values),
               "seed": st.one_of(st.integers(max_value=-1), text_values),
               "detector_quantile": st.one_of(st.floats(min_value=1.0, allow_nan=False),
                                              st.floats(max_value=0.0, allow_nan=False)),
               "calibration_runs": st.integers(max_value=0),
               "nn": st.text(max_size=6).filter(lambda s: s not in ("train", "none")),
               "classifier": st.one_of(st.integers(), text_values)}[key]
        doc["campaign"][key] = draw(bad)
    elif where == "section":
        doc[draw(st.sampled_from(["simulat1on", "sweeps", "x"]))] = {"a": 1}
    elif where == "noise":
        doc["sweep"]["fault_kind"] = [draw(st.one_of(junk, st.integers()))]
    else:
        doc["sweep"]["fault_joint"] = [draw(st.one_of(st.integers(max_value=0),
                                                      st.integers(min_value=7), text_values))]
    return doc


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(bad_documents())
def test_bad_documents_exit_2_one_line_nothing_written(doc):
    _check(*_run(_toml(doc)))


@settings(max_examples=25, deadline=None)
@given(st.text(max_size=200))
def test_random_text_exit_2_one_line_nothing_written(text):
    _check(*_run(text))


def test_missing_config_and_bad_workers(tmp_path):
    for args in (["campaign", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "o")],
                 ["campaign", str(EXAMPLE), "--out", str(tmp_path / "o"),
                  "--workers", "0"]):
        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            rc = main(args)
        _check(rc, err.getvalue(), (tmp_path / "o").exists())
