"""``robofdc diagnose``: residual energies + SVM fault classification (paper Table 3)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from robofdc.cli.common import (add_command, add_robot_flag, int_arg, model_overrides,
                                robot_overrides)

EXAMPLES = """
# Table 3 at the quick size (40,000 windows), split by run; 2000000 is paper scale
robofdc diagnose --samples 40000 --out out/diag
# both SVM kernels, the model kept for recorded logs
robofdc diagnose --kernel linear,rbf --out out/diag --save-model out/model.rfdc
# the data set on 4 local Dask workers, in shards under out/big/shards (rerun to resume)
robofdc diagnose --samples 400000 --out out/big --scheduler local:4
# classify a recorded log (Parquet or CSV) with a saved model, every observer
robofdc diagnose --load-model out/model.rfdc --input log.csv --out out/pred --observer all
# calibrated first on the log's first 2 s, declared fault-free (another robot, controller)
robofdc diagnose --load-model out/model.rfdc --input log.parquet --calibrate 2 --out out/pred
# a ROS 2 bag directory (or a ROS 1 .bag): JointState resampled to the model's rate
robofdc diagnose --load-model out/model.rfdc --input run_bag --topic /joint_states --out out/pred
"""


#: ``--samples`` when not given: :data:`robofdc.diagnosis.QUICK_SAMPLES` (tested equal).
#: Spelled out so that building the parser (every ``robofdc`` call, ``--help``
#: included) does not import the diagnosis and scikit-learn: 2.8 s of each call.
QUICK_SAMPLES = 40_000


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(sub, "diagnose", "fault diagnosis: observers' residual energies + SVM "
                    "(paper Table 3, Figs. 3-7)", EXAMPLES,
                    "Fault diagnosis: simulate runs, run the four observers, classify the "
                    "residual energies of each window with an SVM per observer (paper Table "
                    "3, Figs. 3-7); or classify a recorded log with a saved model.")
    p.add_argument("--config", type=Path, help="TOML configuration: scenario sections, "
                   "[observers], [diagnosis] (keys: `robofdc config`)")
    add_robot_flag(p)
    p.add_argument("--samples", default=QUICK_SAMPLES, type=int_arg("--samples"),
                   help=f"total samples (windows), a multiple of 4; default {QUICK_SAMPLES} "
                   "(quick); 2000000 is paper scale")
    p.add_argument("--split", default="run", help="run (default: no run in both train and "
                   "test) | random (the paper's split)")
    p.add_argument("--kernel", default=None, help="SVM kernel: linear | rbf (Gaussian), or "
                   "several separated by commas, the first the headline (default: "
                   "[diagnosis] kernels, linear)")
    p.add_argument("--seed", type=int_arg("--seed"),
                   help="seed of every draw (default: [simulation] seed)")
    p.add_argument("--out", type=Path, default=Path("diagnose-out"),
                   help="output directory (metrics.json, table3.txt, figures, dataset; "
                   "with --load-model: predictions.parquet, predictions.csv)")
    p.add_argument("--save-model", type=Path, metavar="PATH",
                   help="also save the trained pipeline (observers, network, SVMs) to PATH; "
                   "with --load-model and --calibrate / --healthy: the calibrated model "
                   "(docs/models-and-logs.md)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="generate the data set on Dask: a scheduler's address "
                   "(tcp://host:port) or local:N (N local worker processes); each chunk "
                   "writes --out/shards/chunk-NNNNN.parquet and a rerun with the same "
                   "command reuses them (docs/diagnosis.md)")
    p.add_argument("--load-model", type=Path, metavar="PATH",
                   help="classify --input with a saved model instead of training one")
    p.add_argument("--input", type=Path, metavar="LOG",
                   help="recorded log (.parquet or .csv: t, q1..qn or y1..yn, tau1..taun or "
                   "tau_meas1..n; or a ROS 1 .bag file or ROS 2 bag directory of "
                   "sensor_msgs/JointState) to classify window by window (needs --load-model)")
    p.add_argument("--topic", default=None, metavar="TOPIC",
                   help="with a bag --input: the JointState topic (default: the first by "
                   "name)")
    p.add_argument("--joint-names", default=None, metavar="BAG=ROBOT,...",
                   help="with a bag --input: the bag's joint names of the robot's joints, "
                   "e.g. shoulder=joint1,elbow=joint2,... (ROBOT: a joint name of the "
                   "model's robot or its number 1..n; default: the robot's own names)")
    p.add_argument("--calibrate", default=None, type=float, metavar="SECONDS",
                   help="with --load-model: declare the first SECONDS of each run of --input "
                   "fault-free and calibrate the model on them (nominal model, network, "
                   "residual levels; docs/models-and-logs.md); their windows are reported, "
                   "not counted")
    p.add_argument("--healthy", type=Path, default=None, metavar="LOG",
                   help="with --load-model: calibrate on this fault-free log of the same "
                   "robot instead")
    p.add_argument("--observer", default=None,
                   help="with --load-model: observer whose SVM predicts (default ANHVSO) "
                   "or all")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from robofdc.config import load_scenario
    from robofdc.errors import bad
    from robofdc.diagnosis import (SPLITS, check_kernels, check_references, check_samples,
                                   check_time_base, config_schema, format_table3)
    from robofdc.experiments.diagnose import run_diagnosis
    from robofdc.params import check_choice

    if args.load_model is not None or args.input is not None:
        return _run_load_model(args)
    for flag, value in (("--observer", args.observer), ("--topic", args.topic),
                        ("--joint-names", args.joint_names), ("--calibrate", args.calibrate),
                        ("--healthy", args.healthy)):
        if value is not None:
            raise bad(flag, "only with --load-model", value)
    if args.save_model is not None and args.save_model.is_dir():
        raise bad("--save-model", "a file path, not a directory", str(args.save_model))
    # Validate everything before the (long) computation.
    if args.kernel is not None:
        check_kernels("--kernel", args.kernel)
    split = check_choice("--split", args.split, SPLITS)
    samples = check_samples(args.samples)
    if args.out.exists() and not args.out.is_dir():
        raise bad("--out", "a directory", str(args.out))
    overrides = {"simulation": {"seed": args.seed}, "robot": robot_overrides(args),
                 "model": model_overrides(args)}
    scenario, sections = load_scenario(args.config, overrides, config_schema())
    settings = sections["diagnosis"]
    kernels = check_kernels("--kernel", settings.kernels if args.kernel is None else args.kernel,
                            settings.loss)
    check_time_base(scenario, settings)
    check_references(scenario, settings)

    def say(msg: str) -> None:
        sys.stderr.write(f"diagnose: {msg}\n")

    metrics = run_diagnosis(scenario, settings, samples=samples, split=split, kernel=kernels,
                            seed=scenario.simulation.seed, out_dir=args.out, progress=say,
                            gains=sections.get("observers"), model_path=args.save_model,
                            scheduler=args.scheduler)
    print(format_table3(metrics))
    t = metrics["timings_s"]
    print(f"total {t['total_s']:.1f} s; outputs in {args.out}")
    if args.save_model is not None:
        print(f"model saved to {args.save_model}")
    return 0


def _run_load_model(args: argparse.Namespace) -> int:
    """``--load-model PATH --input LOG``: classify a recording with a saved model."""
    from robofdc.errors import bad
    from robofdc.logs import diagnose_log
    if args.load_model is None:
        raise bad("--input", "--load-model PATH as well (the model that classifies it)",
                  str(args.input))
    if args.input is None:
        raise bad("--load-model", "--input LOG as well (the log to classify)",
                  str(args.load_model))
    for flag, value in (("--config", args.config),
                        ("--seed", args.seed), ("--robot", args.robot),
                        ("--model", args.model), ("--scheduler", args.scheduler)):
        if value is not None:
            raise bad(flag, "no value with --load-model (the model holds its configuration)",
                      str(value))
    observers = None if args.observer is None else [args.observer]
    summary = diagnose_log(args.load_model, args.input, args.out, observers,
                           topic=args.topic, joint_names=args.joint_names,
                           calibrate_s=args.calibrate, healthy=args.healthy,
                           save_model=args.save_model)
    cal = summary["calibration"]
    if cal is not None:
        before, after = cal["torque_rms_before_Nm"], cal["torque_rms_after_Nm"]
        print(f"calibrated on the {cal['stretch']}: torque residual rms "
              f"{max(before):.3g} -> {max(after):.3g} N*m (worst joint), link scales "
              + " ".join(f"{x:.3f}" for x in cal["link_scale"]))
    for name, counts in summary["counts"].items():
        cells = ", ".join(f"{c} {k}" for c, k in counts.items())
        print(f"{name}: {cells} windows")
    print(f"{summary['windows']} windows of {summary['runs']} run(s); predictions in "
          f"{args.out}")
    if args.save_model is not None:
        print(f"calibrated model saved to {args.save_model}")
    return 0
