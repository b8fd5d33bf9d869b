"""Saved diagnosis models: exact round trip, and refusal of foreign or tampered files."""

import hashlib
import io
import json
import pickle
import zipfile
from dataclasses import fields

import numpy as np
import pytest

from robofdc.cli import main
from robofdc.config import load_scenario
from robofdc.errors import ConfigError
from robofdc.diagnosis import (config_schema, config_toml, evaluate, generate_dataset,
                               split_indices)
from robofdc.persist import load_model, model_from_training, model_to_bytes, save_model
from robofdc.sim import run_observer


@pytest.fixture(scope="module")
def trained(tmp_path_factory, tiny_toml):
    """A tiny real diagnosis (the paper's four observers), its trained objects and file."""
    d = tmp_path_factory.mktemp("model")
    cfg = d / "tiny.toml"
    cfg.write_text(tiny_toml)
    scenario, sections = load_scenario(cfg, None, config_schema())
    settings = sections["diagnosis"]
    data = generate_dataset(scenario, settings, 2000, 1, gains=sections["observers"])
    train, test = split_indices(data.label, data.run, data.design.run_class, "run",
                                settings.test_fraction, 1)
    fitted = {}
    evaluate(data.features, data.label, train, test, settings, "linear", 1, fitted=fitted)
    model = model_from_training(scenario, settings, data.observers, fitted, data.features,
                                data.label, train, "linear",
                                config_toml(scenario, settings, sections["observers"]))
    path = d / "tiny.rfdc"
    save_model(model, path)
    return {"dir": d, "cfg": cfg, "data": data, "model": model, "path": path}


def _rewrite(src, dst, replace=None, drop=(), add=None, manifest=None, fix_sums=True):
    """Copy a model file, changing members (and, by default, their checksums)."""
    with zipfile.ZipFile(src) as zf:
        members = {n: zf.read(n) for n in zf.namelist()}
    m = json.loads(members.pop("manifest.json"))
    members.update(replace or {})
    members.update(add or {})
    for k in drop:
        members.pop(k)
    if fix_sums:
        m["members"] = {k: hashlib.sha256(v).hexdigest() for k, v in members.items()}
    if manifest:
        manifest(m)
    with zipfile.ZipFile(dst, "w") as zf:
        zf.writestr("manifest.json", json.dumps(m))
        for k, v in members.items():
            zf.writestr(k, v)
    return dst


def _assert_same_content(a, b, features):
    """Two diagnosis models hold the same content: manifest (apart from the member
    checksums a file adds: zip and npz members carry their write time), network
    weights, reference energies, fitted classifier state, and the classifiers'
    predictions and decision values on the same features. Every comparison is exact."""
    def strip(m):
        return {k: v for k, v in m.items() if k != "members"}
    assert strip(a.manifest) == strip(b.manifest)
    assert list(a.observers) == list(b.observers) == a.manifest["observers"]
    assert a.network is not None and b.network is not None  # the tiny model trains one
    for f in fields(a.network):
        np.testing.assert_array_equal(getattr(a.network, f.name), getattr(b.network, f.name),
                                      err_msg=f.name)
    assert list(a.reference) == list(b.reference) == a.manifest["observers"]
    for name in a.manifest["observers"]:
        np.testing.assert_array_equal(a.reference[name], b.reference[name], err_msg=name)
        ca, cb = a.classifiers[name], b.classifiers[name]
        np.testing.assert_array_equal(ca.classes_, cb.classes_)
        for attr in ("mean_", "scale_"):
            np.testing.assert_array_equal(getattr(ca.named_steps["scale"], attr),
                                          getattr(cb.named_steps["scale"], attr))
        ea, eb = ca.named_steps["svm"].estimators_, cb.named_steps["svm"].estimators_
        assert len(ea) == len(eb) == 6  # one-against-one over 4 classes
        for u, v in zip(ea, eb):
            np.testing.assert_array_equal(u.coef_, v.coef_)
            np.testing.assert_array_equal(u.intercept_, v.intercept_)
        X = features[name].astype(float)
        np.testing.assert_array_equal(ca.predict(X), cb.predict(X))
        np.testing.assert_array_equal(ca.decision_function(X), cb.decision_function(X))


def test_round_trip_gives_identical_predictions_and_residuals(trained):
    data, model = trained["data"], trained["model"]
    loaded = load_model(trained["path"])
    assert loaded.manifest["observers"] == ["VSO", "HVSO", "NHVSO", "ANHVSO"]
    assert loaded.manifest["default_observer"] == "ANHVSO"
    assert (loaded.window, loaded.hop, loaded.warmup) == (20, 2, 100)
    _assert_same_content(model, loaded, data.features)
    # The classes predicted are not all one (the comparison above would then be weak).
    assert len(np.unique(loaded.classifiers["ANHVSO"].predict(
        data.features["ANHVSO"].astype(float)))) > 1
    # The rebuilt observers (nominal model, gains, network) give bit-identical residuals.
    rng = np.random.default_rng(0)
    t = np.arange(300) * loaded.dt
    y = (0.1 * np.sin(2 * np.pi * t)[:, None] * np.ones(6))[None]
    y = y + 1e-5 * rng.normal(size=(1, 300, 6))
    tau = rng.normal(size=(1, 300, 6))
    for name in ("VSO", "ANHVSO"):
        a = run_observer(data.observers[name], y, tau, loaded.dt)
        b = run_observer(loaded.observers[name], y, tau, loaded.dt)
        np.testing.assert_array_equal(a.position_residual, b.position_residual)
        np.testing.assert_array_equal(a.torque_residual, b.torque_residual)
    # Saving the loaded model again gives the same content, with the same members.
    again = load_model(save_model(loaded, trained["dir"] / "again.rfdc"))
    assert set(again.manifest["members"]) == set(loaded.manifest["members"]) == {
        "network.npz", "nominal.json", "reference.npz",
        *(f"svm/{n}.skops" for n in loaded.observers)}
    _assert_same_content(loaded, again, data.features)
    _assert_same_content(model, again, data.features)


def test_cli_save_model_writes_a_loadable_file(trained, cli_model):
    # the command run by the cli_model fixture (conftest.py), shared with the log tests
    assert cli_model["cfg"].read_text() == trained["cfg"].read_text()
    assert cli_model["rc"] == 0
    assert f"model saved to {cli_model['model']}" in cli_model["stdout"]
    m = load_model(cli_model["model"])
    # Same seed, same configuration: the CLI's model predicts as the library's.
    X = trained["data"].features["ANHVSO"].astype(float)
    np.testing.assert_array_equal(m.classifiers["ANHVSO"].predict(X),
                                  trained["model"].classifiers["ANHVSO"].predict(X))
    # no temporaries
    assert not [p for p in cli_model["dir"].iterdir() if p.name.startswith(".")]


def _refused(path, *words):
    with pytest.raises(ConfigError) as exc:
        load_model(path)
    msg = str(exc.value)
    assert "\n" not in msg and msg.startswith("--load-model: ")
    for w in words:
        assert w in msg, msg
    return msg


def test_pickle_renamed_is_refused_without_unpickling(tmp_path):
    class Boom:
        def __reduce__(self):
            return (pytest.fail, ("unpickled!",))
    path = tmp_path / "evil.rfdc"
    path.write_bytes(pickle.dumps(Boom()))
    _refused(path, "not a valid container")


def test_untrusted_type_in_a_classifier_is_refused(trained, tmp_path):
    import skops.io as sio
    from sklearn.pipeline import Pipeline
    from sklearn.preprocessing import FunctionTransformer
    import os
    evil = sio.dumps(Pipeline([("f", FunctionTransformer(func=os.system))]))
    path = _rewrite(trained["path"], tmp_path / "untrusted.rfdc",
                    replace={"svm/ANHVSO.skops": evil})
    msg = _refused(path, "trusted types", "svm/ANHVSO.skops")
    assert "system" in msg


def test_trusted_but_foreign_pipeline_is_refused(trained, tmp_path):
    # Every type here is one skops trusts by default; the structure check refuses it.
    import skops.io as sio
    from sklearn.pipeline import Pipeline
    from sklearn.preprocessing import FunctionTransformer
    other = sio.dumps(Pipeline([("f", FunctionTransformer(func=np.sin))]))
    path = _rewrite(trained["path"], tmp_path / "foreign.rfdc",
                    replace={"svm/ANHVSO.skops": other})
    _refused(path, "classifier ANHVSO")


def test_pickled_array_in_npz_is_refused(trained, tmp_path):
    buf = io.BytesIO()
    np.savez(buf, **{n: np.array([{"a": 1}], dtype=object)
                     for n in ("VSO", "HVSO", "NHVSO", "ANHVSO")})
    path = _rewrite(trained["path"], tmp_path / "objnpz.rfdc",
                    replace={"reference.npz": buf.getvalue()})
    _refused(path, "unreadable array member")


@pytest.mark.parametrize("cut", [0.5, 0.9, 0.999])
def test_truncated_file_is_refused(trained, tmp_path, cut):
    blob = trained["path"].read_bytes()
    path = tmp_path / "cut.rfdc"
    path.write_bytes(blob[:int(cut * len(blob))])
    _refused(path)


def test_corrupted_bytes_are_refused(trained, tmp_path):
    blob = bytearray(trained["path"].read_bytes())
    for k in range(0, len(blob) - 200, 997):  # flip bytes throughout the members
        blob[k + 100] ^= 0xFF
    path = tmp_path / "flip.rfdc"
    path.write_bytes(bytes(blob))
    _refused(path)


def test_member_swapped_without_checksum_is_refused(trained, tmp_path):
    with zipfile.ZipFile(trained["path"]) as zf:
        other = zf.read("svm/VSO.skops")
    path = _rewrite(trained["path"], tmp_path / "swap.rfdc",
                    replace={"svm/ANHVSO.skops": other}, fix_sums=False)
    _refused(path, "checksum")


@pytest.mark.parametrize("change, words", [
    (dict(add={"payload.pkl": b"x"}), ("members",)),
    (dict(drop=("network.npz",), fix_sums=False), ("members",)),
    (dict(manifest=lambda m: m.update(format="something-else")), ("format",)),
    (dict(manifest=lambda m: m.update(format_version=99)), ("format_version",)),
    (dict(manifest=lambda m: m.update(window_ticks="20")), ("window_ticks",)),
    (dict(manifest=lambda m: m.update(config_toml="[nonsense]\nx = 1\n")), ("nonsense",)),
])
def test_inconsistent_containers_are_refused(trained, tmp_path, change, words):
    path = _rewrite(trained["path"], tmp_path / "bad.rfdc", **change)
    _refused(path, *words)


def test_cli_refuses_a_bad_model_with_one_line_and_exit_2(trained, tmp_path, capsys):
    path = tmp_path / "evil.rfdc"
    path.write_bytes(pickle.dumps({"a": 1}))
    log = tmp_path / "log.csv"
    log.write_text("t\n0\n")
    out = tmp_path / "out"
    rc = main(["diagnose", "--load-model", str(path), "--input", str(log), "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and err.startswith("robofdc: error: --load-model")
    assert not out.exists()
    rc = main(["diagnose", "--load-model", str(tmp_path / "missing.rfdc"), "--input", str(log),
               "--out", str(out)])
    assert rc == 2 and "existing model file" in capsys.readouterr().err


def test_gaussian_kernel_pipeline_round_trips(trained, tmp_path):
    """The Gaussian SVM (NystroemSVC) is stored and loaded with the trusted types."""
    from robofdc.classify import NystroemSVC, make_svm
    data, model = trained["data"], trained["model"]
    X = {n: f.astype(float) for n, f in data.features.items()}
    rbf = {n: make_svm("rbf", n_components=20, seed=0).fit(X[n], data.label) for n in X}
    m = type(model)({**model.manifest, "kernel": "rbf"}, model.observers, rbf,
                    model.reference, model.network)
    loaded = load_model(save_model(m, tmp_path / "rbf.rfdc"))
    assert loaded.manifest["kernel"] == "rbf"
    for n in X:
        a, b = rbf[n].named_steps["svm"], loaded.classifiers[n].named_steps["svm"]
        assert type(b) is NystroemSVC
        for attr in ("landmarks_", "coef_", "intercept_", "pairs_", "classes_"):
            np.testing.assert_array_equal(getattr(a, attr), getattr(b, attr))
        np.testing.assert_array_equal(loaded.classifiers[n].predict(X[n]), rbf[n].predict(X[n]))


def test_per_machine_nystroem_files_still_load(trained, tmp_path):
    """Gaussian SVMs of older files (one Nystroem -> LinearSVC pipeline per binary
    machine inside OneVsOneClassifier) are still read."""
    from sklearn.kernel_approximation import Nystroem
    from sklearn.multiclass import OneVsOneClassifier
    from sklearn.pipeline import Pipeline
    from sklearn.preprocessing import StandardScaler
    from sklearn.svm import LinearSVC

    from robofdc.classify import LogEnergy
    data, model = trained["data"], trained["model"]
    X = {n: f.astype(float) for n, f in data.features.items()}
    old = {n: Pipeline([("log", LogEnergy()), ("scale", StandardScaler()),
                        ("svm", OneVsOneClassifier(Pipeline([
                            ("nystroem", Nystroem(n_components=10, random_state=0)),
                            ("svm", LinearSVC())])))]).fit(X[n], data.label) for n in X}
    m = type(model)({**model.manifest, "kernel": "rbf"}, model.observers, old,
                    model.reference, model.network)
    loaded = load_model(save_model(m, tmp_path / "old.rfdc"))
    for n in X:
        np.testing.assert_array_equal(loaded.classifiers[n].predict(X[n]), old[n].predict(X[n]))
