"""ObserverGains validation: one-line ConfigErrors naming the parameter."""

from __future__ import annotations

import dataclasses
import math

import pytest

from robofdc.errors import ConfigError
from robofdc.observers import CONFIG_SECTIONS, ObserverGains
from robofdc.params import from_mapping


@pytest.mark.parametrize("field", [f.name for f in dataclasses.fields(ObserverGains)])
@pytest.mark.parametrize("value", [-1.0, math.nan, math.inf, "x"])
def test_bad_gain_is_a_one_line_config_error(field, value):
    with pytest.raises(ConfigError) as exc:
        ObserverGains(**{field: value})
    msg = str(exc.value)
    assert field in msg and "\n" not in msg


def test_every_gain_has_unit_and_doc():
    for f in dataclasses.fields(ObserverGains):
        assert f.metadata.get("unit") and len(f.metadata.get("doc", "")) > 10, f.name


def test_section_from_mapping():
    g = from_mapping(CONFIG_SECTIONS["observers"], {"psi": 20.0}, "observers")
    assert g.psi == 20.0
    with pytest.raises(ConfigError, match="observers.nope"):
        from_mapping(ObserverGains, {"nope": 1}, "observers")
    with pytest.raises(ConfigError, match="observers.vso_mu1"):
        from_mapping(ObserverGains, {"vso_mu1": -2}, "observers")


def test_zero_allowed_only_where_documented():
    ObserverGains(vso_mu2=0.0, boundary_layer=0.0)
    with pytest.raises(ConfigError):
        ObserverGains(vso_mu1=0.0)
    with pytest.raises(ConfigError):
        ObserverGains(psi=0.0)
