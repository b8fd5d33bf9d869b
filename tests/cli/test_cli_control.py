"""``robofdc control`` from the command line: outputs and one-line errors, exit 2."""

import json

import pytest

from robofdc.cli import main


def test_control_writes_metrics_and_figures(tmp_path):
    out = tmp_path / "run"
    rc = main(["control", "--controllers", "BVSC,FBVSC", "--fault", "sensor", "--duration",
               "0.9", "--onset", "0.6", "--seed", "3", "--out", str(out)])
    assert rc == 0
    m = json.loads((out / "control_metrics.json").read_text())
    assert list(m) == ["BVSC", "FBVSC"] and list(m["BVSC"]) == ["normal", "sensor"]
    assert (out / "fig08_position_tracking.png").exists()
    assert (out / "fig10_sensor_position_difference.png").exists()
    assert not (out / "fig09_actuator_position_difference.png").exists()


@pytest.mark.parametrize("args, fragment", [
    (["--controllers", "VSC,PID"], "--controllers"),
    (["--fault", "leak"], "--fault"),
    (["--joint", "7"], "joint"),
    (["--duration", "-1"], "duration_s"),
    (["--config", "NEG"], "control.zeta1_per_s"),
    (["--config", "/nonexistent/x.toml"], "--config"),
])
def test_bad_input_one_line_exit_2_nothing_written(tmp_path, capsys, args, fragment):
    if "NEG" in args:
        cfg = tmp_path / "neg.toml"
        cfg.write_text("[control]\nzeta1_per_s = -3.0\n")
        args = [str(cfg) if a == "NEG" else a for a in args]
    out = tmp_path / "out"
    rc = main(["control", *args, "--duration", "0.8", "--out", str(out)]
              if "--duration" not in args else ["control", *args, "--out", str(out)])
    assert rc == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("robofdc: error:") and fragment in err and "\n" not in err
    assert not out.exists() or not any(out.iterdir())
