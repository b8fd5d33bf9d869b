"""``--robot`` on the commands: other robots end to end (tiny), and bad robots refused
in one line with exit code 2 and nothing written."""

from __future__ import annotations

import json

import numpy as np
import pytest

from robofdc.cli import main
from robofdc.robots import load

_LINK = ('<link name="{name}"><inertial><origin xyz="0 0 0.1"/><mass value="1"/>'
         '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>'
         '</link>\n')
_JOINT = ('<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
          '<origin xyz="0 0 0.2"/><axis xyz="0 0 1"/>'
          '<limit lower="-1" upper="1" effort="10" velocity="2"/></joint>\n')


def urdf(path, kinds):
    parts = ['<robot name="arm">\n<link name="base"/>\n']
    parent = "base"
    for i, kind in enumerate(kinds):
        child = f"l{i + 1}"
        parts += [_LINK.format(name=child),
                  _JOINT.format(name=f"j{i + 1}", kind=kind, parent=parent, child=child)]
        parent = child
    path.write_text("".join(parts) + "</robot>\n")
    return path


BAD_ROBOTS = {
    "prismatic": (lambda d: urdf(d / "slide.urdf", ["revolute", "prismatic"]),
                  r"robot.urdf: expected revolute joints only, got '.*slide\.urdf' "
                  r"\(joint 'j2' is prismatic\)"),
    "floating": (lambda d: urdf(d / "float.urdf", ["floating", "revolute"]),
                 r"robot.urdf: expected revolute joints only, got .*floating"),
    "missing": (lambda d: d / "nowhere.urdf",
                r"robot.urdf: expected .*, got '.*nowhere\.urdf' \(.*no such file\)"),
    "malformed": (lambda d: (d / "bad.urdf", (d / "bad.urdf").write_text("<robot><link"))[0],
                  r"robot.urdf: expected .*, got '.*bad\.urdf' \(not well-formed XML"),
    "unknown name": (lambda d: "kuka", r"robot.name: expected one of \['puma560'"),
}


@pytest.mark.parametrize("case", list(BAD_ROBOTS))
@pytest.mark.parametrize("command", ["simulate", "diagnose", "control", "reproduce"])
def test_bad_robot_one_line_exit_2_nothing_written(tmp_path, capsys, case, command):
    make, pattern = BAD_ROBOTS[case]
    robot = str(make(tmp_path))
    out = tmp_path / "out"
    target = out / "run.parquet" if command == "simulate" else out
    extra = ["--scale", "smoke"] if command == "reproduce" else []
    rc = main([command, "--robot", robot, "--out", str(target), *extra])
    assert rc == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith("robofdc: error: ")
    assert __import__("re").search(pattern, err), err
    assert not out.exists()


def test_robot_from_a_configuration_file(tmp_path, capsys):
    cfg = tmp_path / "arm.toml"
    path = urdf(tmp_path / "arm.urdf", ["revolute"] * 3)
    cfg.write_text(f'[robot]\nurdf = "{path}"\n[simulation]\nduration_s = 0.2\n')
    out = tmp_path / "run.parquet"
    assert main(["simulate", "--config", str(cfg), "--out", str(out)]) == 0
    import pyarrow.parquet as pq
    table = pq.read_table(out)
    assert "q3" in table.column_names and "q4" not in table.column_names
    assert np.isfinite(table.column("tau3").to_numpy()).all()
    assert f'urdf = "{path}"' in table.schema.metadata[b"robofdc.config"].decode()


def test_panda_control_all_five_controllers_finite_within_effort_limits(tmp_path):
    out = tmp_path / "ctl"
    rc = main(["control", "--robot", "panda", "--fault", "actuator", "--joint", "7",
               "--duration", "0.7", "--onset", "0.55", "--out", str(out)])
    assert rc == 0
    metrics = json.loads((out / "control_metrics.json").read_text())
    assert list(metrics) == ["VSC", "BVSC", "FBVSC", "MFBVSC", "AMFBVSC"]
    tau_max = load("panda").tau_max
    for name, per_fault in metrics.items():
        for fault, m in per_fault.items():
            assert m["finite"], (name, fault)
            assert len(m["max_abs_torque_Nm"]) == 7
            # the whole run, start-up included: |tau| <= tau_max on every joint
            assert max(m["peak_torque_over_limit"]) <= 1.0, (name, fault)
            assert np.all(np.asarray(m["max_abs_torque_Nm"]) <= tau_max)


def test_campaign_takes_robot_too(tmp_path, capsys):
    from robofdc.campaign.design import load_campaign
    cfg = tmp_path / "c.toml"
    cfg.write_text('[simulation]\nduration_s = 1.2\n[fault]\nonset_s = 0.7\n'
                   '[diagnosis]\nwarmup_s = 0.4\nwindow_s = 0.1\nonset_min_s = 0.5\n'
                   'onset_max_s = 0.9\n[campaign]\ndesign = "grid"\n'
                   '[sweep]\nfault_joint = [7]\n')
    c = load_campaign(cfg, robot={"name": "panda", "urdf": ""})
    assert c.sections["robot"].name == "panda" and c.sections["noise"].n_joints == 7
    make, pattern = BAD_ROBOTS["prismatic"]
    out = tmp_path / "out"
    rc = main(["campaign", str(cfg), "--robot", str(make(tmp_path)), "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "\n" not in err and __import__("re").search(pattern, err), err
    assert not out.exists()
