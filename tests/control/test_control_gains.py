"""Controller gains: units documented, bad values refused with one-line errors."""

import dataclasses

import pytest

from robofdc.control.gains import (AdaptiveGains, BacksteppingGains, ControlSettings,
                                   FuzzyPIDGains, ObserverFeedbackGains, VSCGains)
from robofdc.config import build_sections
from robofdc.errors import ConfigError
from robofdc.experiments.control import CONFIG_SECTIONS


@pytest.mark.parametrize("cls", [VSCGains, BacksteppingGains, FuzzyPIDGains,
                                 ObserverFeedbackGains, AdaptiveGains, ControlSettings])
def test_every_field_has_unit_and_doc(cls):
    for f in dataclasses.fields(cls):
        assert f.metadata.get("unit") and f.metadata.get("doc"), f.name


@pytest.mark.parametrize("cls, field", [
    (VSCGains, "bandwidth_rad_s"), (VSCGains, "mu1_rad_s2"),
    (BacksteppingGains, "zeta1_per_s"), (BacksteppingGains, "k1_per_s"),
    (BacksteppingGains, "mu1_rad_s3"), (FuzzyPIDGains, "e_gain"),
    (FuzzyPIDGains, "pi_gain_per_s"), (AdaptiveGains, "e_scale_rad"),
    (ObserverFeedbackGains, "fault_cutoff_hz"), (ObserverFeedbackGains, "jump_hold_s"),
])
def test_negative_gain_refused(cls, field):
    with pytest.raises(ConfigError) as exc:
        cls(**{field: -1.0})
    msg = str(exc.value)
    assert field in msg and "\n" not in msg


def test_switching_conditions():
    with pytest.raises(ConfigError, match="mu2_rad_s2"):
        VSCGains(mu1_rad_s2=0.5, mu2_rad_s2=1.0)
    with pytest.raises(ConfigError, match="mu2_rad_s3"):
        BacksteppingGains(mu1_rad_s3=0.5, mu2_rad_s3=1.0)
    with pytest.raises(ConfigError, match="d_max"):
        AdaptiveGains(d_min=2.0, d_max=1.0)


def test_settings_errors_use_the_file_names():
    with pytest.raises(ConfigError, match=r"^control\.fuzzy_e_gain: expected"):
        build_sections({"control": {"fuzzy_e_gain": -2.0}}, CONFIG_SECTIONS)
    with pytest.raises(ConfigError, match=r"^control\.vsc_mu1_rad_s2: expected"):
        build_sections({"control": {"vsc_mu1_rad_s2": -2.0}}, CONFIG_SECTIONS)
    with pytest.raises(ConfigError, match=r"^control\.zeta2_per_s"):
        build_sections({"control": {"zeta2_per_s": -1}}, CONFIG_SECTIONS)
    with pytest.raises(ConfigError, match=r"control\.bogus"):
        build_sections({"control": {"bogus": 1}}, CONFIG_SECTIONS)


def test_settings_build_parts():
    s = ControlSettings(zeta1_per_s=7.0, fuzzy_e_gain=3.0, adapt_d_max=2.0)
    assert s.backstepping().zeta1_per_s == 7.0
    assert s.fuzzy().e_gain == 3.0
    assert s.adaptive().d_max == 2.0


def test_network_training_settings():
    # the training noise must never be the test noise
    with pytest.raises(ConfigError, match="network_seed_offset"):
        ControlSettings(network_seed_offset=0)
    with pytest.raises(ConfigError, match="network_train_runs"):
        ControlSettings(network_train_runs=0)
    with pytest.raises(ConfigError, match="train_network"):
        ControlSettings(train_network=1)


def test_adaptation_setting():
    # a configuration without the key gets the disturbance reading; a bad value is one
    # line naming the file's key
    assert build_sections({"control": {}}, CONFIG_SECTIONS)["control"].adaptation == "disturbance"
    assert ControlSettings().adaptive().adaptation == "disturbance"
    s = build_sections({"control": {"adaptation": "printed"}}, CONFIG_SECTIONS)["control"]
    assert s.adaptive().adaptation == "printed"
    with pytest.raises(ConfigError, match=r"^control\.adaptation: expected") as exc:
        build_sections({"control": {"adaptation": "fuzzy"}}, CONFIG_SECTIONS)
    assert "\n" not in str(exc.value)
    with pytest.raises(ConfigError, match=r"^control\.adapt_boundary_rad_s"):
        build_sections({"control": {"adapt_boundary_rad_s": 0.0}}, CONFIG_SECTIONS)
    with pytest.raises(ConfigError, match=r"^control\.adapt_mu_rad_s2"):
        build_sections({"control": {"adapt_mu_rad_s2": -1.0}}, CONFIG_SECTIONS)
    with pytest.raises(ConfigError, match="adaptation"):
        AdaptiveGains(adaptation=1)
