"""Fault specifications, signals and labels."""

import numpy as np
import pytest

from robofdc.errors import ConfigError
from robofdc.faults import CLASSES, FaultBatch, FaultSpec


def test_signals_per_kind():
    a, s = FaultSpec("actuator", joint=2, actuator_Nm=-0.2).signals()
    assert a.tolist() == [0, -0.2, 0, 0, 0, 0] and not s.any()
    a, s = FaultSpec("sensor", joint=(1, 6), sensor_deg=0.015).signals()
    assert not a.any()
    np.testing.assert_allclose(s[[0, 5]], np.deg2rad(0.015))
    a, s = FaultSpec("actuator-sensor", joint=3).signals()
    assert a[2] == 0.2 and s[2] == np.deg2rad(0.015)
    a, s = FaultSpec("none").signals()
    assert not a.any() and not s.any()


def test_labels_switch_at_onset():
    batch = FaultBatch.from_specs([FaultSpec("none"), FaultSpec("sensor", joint=4, onset_s=0.5),
                                   FaultSpec("actuator-sensor", joint=(5, 2), onset_s=0.0)])
    t = np.array([0.0, 0.49, 0.5, 1.0])
    cls, joint = batch.labels(t)
    assert cls.tolist() == [[0, 0, 0, 0], [0, 0, 2, 2], [3, 3, 3, 3]]
    assert joint.tolist() == [[0, 0, 0, 0], [0, 0, 4, 4], [5, 5, 5, 5]]
    assert CLASSES[3] == "actuator-sensor"


@pytest.mark.parametrize("kwargs, name", [
    ({"kind": "leak"}, "kind"), ({"joint": 0}, "joint"), ({"joint": 65}, "joint"),
    ({"joint": (2, 2)}, "joint"), ({"joint": ()}, "joint"), ({"actuator_Nm": float("nan")}, "actuator_Nm"),
    ({"sensor_deg": float("inf")}, "sensor_deg"), ({"onset_s": -1.0}, "onset_s"),
    ({"joint": 2.5}, "joint"),
])
def test_bad_fault_specs(kwargs, name):
    with pytest.raises(ConfigError) as info:
        FaultSpec(**kwargs)
    assert str(info.value).startswith(name)


def test_a_joint_beyond_the_robot_is_refused_where_the_robot_is_known():
    # FaultSpec alone does not know the robot: 7 is a joint of the Panda; the PUMA 560's
    # scenario and the fault signals of 6 joints refuse it
    spec = FaultSpec(kind="actuator", joint=7)
    with pytest.raises(ConfigError, match=r"^fault\.joint: expected a joint number 1\.\.6"):
        spec.signals(6)
    assert spec.signals(7)[0][6] == spec.actuator_Nm
