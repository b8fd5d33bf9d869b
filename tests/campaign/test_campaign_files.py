"""Campaign files without a cluster: safe classifier loading, temporaries, shard checks."""

import numpy as np
import pytest
import skops.io as sio
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.pipeline import Pipeline

from robofdc.campaign.runner import clean_temporaries, shard_ok
from robofdc.campaign.tasks import load_classifier
from robofdc.classify import make_svm
from robofdc.errors import ConfigError
from robofdc.io import write_table


def _data(seed=0):
    rng = np.random.default_rng(seed)
    X = 10 ** rng.normal(size=(80, 12))
    y = np.repeat(np.arange(4), 20)
    X[y == 1, 7] *= 100.0
    return X, y


def test_stored_svm_round_trips_with_trusted_types_only(tmp_path):
    X, y = _data()
    model = make_svm("linear", seed=0).fit(X, y)
    path = tmp_path / "classifier-ANHVSO.skops"
    path.write_bytes(sio.dumps(model))
    loaded = load_classifier(path)
    np.testing.assert_array_equal(loaded.predict(X), model.predict(X))


class Foreign(TransformerMixin, BaseEstimator):
    """A type neither skops nor the campaign trusts."""

    def fit(self, X, y=None):
        return self

    def transform(self, X):
        return X


def test_untrusted_type_is_refused_before_loading(tmp_path):
    X, y = _data()
    model = Pipeline([("foreign", Foreign()), ("svm", make_svm("linear"))]).fit(X, y)
    path = tmp_path / "classifier-VSO.skops"
    path.write_bytes(sio.dumps(model))
    with pytest.raises(ConfigError, match="trusted types"):
        load_classifier(path)


def test_temporaries_removed_and_foreign_shards_rejected(tmp_path):
    shards = tmp_path / "shards"
    shards.mkdir()
    (shards / ".point-000001.parquet.x1.tmp").write_bytes(b"partial")
    (tmp_path / ".campaign.json.123.tmp").write_text("{")
    keep = shards / "point-000002.parquet"
    write_table(keep, {"a": np.arange(3)}, {"robofdc.design_hash": "abc"})
    assert clean_temporaries(tmp_path) == 2
    assert sorted(p.name for p in shards.iterdir()) == ["point-000002.parquet"]
    assert shard_ok(keep, "abc") and not shard_ok(keep, "other")
    (shards / "point-000003.parquet").write_bytes(b"PAR1 truncated")
    assert not shard_ok(shards / "point-000003.parquet", "abc")
