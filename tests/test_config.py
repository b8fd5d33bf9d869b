"""Configuration loading: defaults, overrides, refusal of unknown keys and bad values."""

import math

import pytest

from robofdc.config import SCENARIO_SECTIONS, describe_schema, load_scenario, read_toml, to_toml
from robofdc.errors import ConfigError
from robofdc.faults import FaultSpec
from robofdc.scenario import Scenario


def write(tmp_path, text):
    p = tmp_path / "c.toml"
    p.write_text(text)
    return p


def test_defaults_without_file():
    scenario, sections = load_scenario(None)
    assert scenario == Scenario()
    assert set(sections) == set(SCENARIO_SECTIONS)


def test_file_and_overrides(tmp_path):
    p = write(tmp_path, '[simulation]\nduration_s = 2.5\n[fault]\nkind = "sensor"\njoint = [3]\n')
    scenario, _ = load_scenario(p, {"simulation": {"seed": 7, "runs": None}})
    assert scenario.simulation.duration_s == 2.5
    assert scenario.simulation.seed == 7
    assert scenario.simulation.runs == 1  # None overrides are ignored
    assert scenario.fault == FaultSpec(kind="sensor", joint=(3,))


def test_round_trip_through_toml(tmp_path):
    scenario, sections = load_scenario(None, {"fault": {"kind": "actuator", "joint": 4}})
    p = write(tmp_path, to_toml(sections))
    again, _ = load_scenario(p)
    assert again == scenario


@pytest.mark.parametrize("text, fragment", [
    ("[simulaton]\nduration_s = 1\n", "simulaton"),
    ("[simulation]\nduraton_s = 1\n", "simulation.duraton_s"),
    ("[simulation]\nduration_s = -1\n", "simulation.duration_s"),
    ("[simulation]\nduration_s = 0\n", "simulation.duration_s"),
    ("[simulation]\nrate_hz = 0\n", "simulation.rate_hz"),
    ("[simulation]\nduration_s = nan\n", "simulation.duration_s"),
    ("[fault]\nkind = \"bogus\"\n", "fault.kind"),
    ("[fault]\njoint = 7\n", "fault.joint"),
    ("[fault]\nactuator_Nm = nan\n", "fault.actuator_Nm"),
    ("[noise]\nposition_deg = -0.1\n", "noise.position_deg"),
    ("[noise]\ntorque_Nm = [1, 2]\n", "noise.torque_Nm"),
    ("[trajectory]\namplitude_deg = \"x\"\n", "trajectory.amplitude_deg"),
    ("[trajectory]\namplitude_scale = [-0.1, 1.0]\n", "trajectory.amplitude_scale"),
    ("[trajectory]\nfrequency_scale = [1.25, 0.75]\n", "trajectory.frequency_scale"),
    ("[trajectory]\namplitude_scale = [0.75, nan]\n", "trajectory.amplitude_scale"),
    ("[trajectory]\nfrequency_scale = 1.0\n", "trajectory.frequency_scale"),
    ("[trajectory]\nvariation = \"always\"\n", "trajectory.variation"),
    ("[model]\nmass_scale = 0\n", "model.mass_scale"),
    ("simulation = 3\n", "simulation"),
    ("[simulation\n", "--config"),
])
def test_bad_configs_name_the_key(tmp_path, text, fragment):
    with pytest.raises(ConfigError) as info:
        load_scenario(write(tmp_path, text))
    msg = str(info.value)
    assert fragment in msg
    assert "\n" not in msg


def test_unreadable_config(tmp_path):
    with pytest.raises(ConfigError, match="--config"):
        read_toml(tmp_path / "missing.toml")
    d = tmp_path / "dir.toml"
    d.mkdir()
    with pytest.raises(ConfigError, match="--config"):
        read_toml(d)


def test_every_key_documented_with_unit():
    text = describe_schema()
    for cls in SCENARIO_SECTIONS.values():
        import dataclasses
        for f in dataclasses.fields(cls):
            assert f.metadata.get("unit"), f"{cls.__name__}.{f.name} has no unit"
            assert f.metadata.get("doc"), f"{cls.__name__}.{f.name} has no description"
            assert f.name in text


def test_n_steps_and_dt():
    s, _ = load_scenario(None, {"simulation": {"duration_s": 0.5, "rate_hz": 2000.0}})
    assert s.simulation.n_steps == 1000
    assert math.isclose(s.simulation.dt, 5e-4)


@pytest.mark.parametrize("key", ["bo\x85gus", "a\u2028b", "x\ny", "t\rz"])
def test_key_with_line_breaks_stays_one_line(tmp_path, key, capsys):
    """A key read from a file may hold any character: the CLI error stays one line."""
    from robofdc.cli import main
    p = tmp_path / "c.toml"
    escaped = "".join(c if c.isprintable() else f"\\u{ord(c):04x}" for c in key)
    p.write_text(f'[fault]\n"{escaped}" = 1\n')
    assert main(["simulate", "--config", str(p)]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and err.startswith("robofdc: error: fault.")


def test_config_command_lists_the_reference_family(capsys):
    from robofdc.cli import main
    assert main(["config"]) == 0
    out = capsys.readouterr().out
    for key, unit, default in (("variation", "-", "'fixed'"),
                               ("amplitude_scale", "-", "(0.75, 1.25)"),
                               ("frequency_scale", "-", "(0.75, 1.25)"),
                               ("random_phase", "-", "True"), ("motion", "-", "'varied'")):
        line = next(x for x in out.splitlines() if x.strip().startswith(key + " "))
        assert f"[{unit}]" in line and f"default {default}" in line, line
