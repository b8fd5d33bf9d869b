"""``robofdc diagnose``: residual energies + SVM fault classification (paper Table 3)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    from robofdc.experiments.diagnose import QUICK_SAMPLES
    p = sub.add_parser("diagnose", help="fault diagnosis: observers' residual energies + SVM "
                       "(paper Table 3, Figs. 3-7)")
    p.add_argument("--config", type=Path, help="TOML configuration: scenario sections, "
                   "[observers], [diagnosis] (keys: `robofdc config`)")
    p.add_argument("--samples", default=QUICK_SAMPLES, type=_int_arg("--samples"),
                   help=f"total samples (windows), a multiple of 4; default {QUICK_SAMPLES} "
                   "(quick); 2000000 is paper scale")
    p.add_argument("--split", default="run", help="run (default: no run in both train and "
                   "test) | random (the paper's split)")
    p.add_argument("--kernel", default="linear", help="SVM kernel: linear (default) | rbf")
    p.add_argument("--seed", type=_int_arg("--seed"),
                   help="seed of every draw (default: [simulation] seed)")
    p.add_argument("--out", type=Path, default=Path("diagnose-out"),
                   help="output directory (metrics.json, table3.txt, figures, dataset)")
    p.set_defaults(func=run)


def _int_arg(name: str):
    def parse(text: str) -> int:
        from robofdc.errors import bad
        try:
            return int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(str(bad(name, "an integer", text))) from None
    return parse


def run(args: argparse.Namespace) -> int:
    from robofdc.classify import KERNELS
    from robofdc.config import load_scenario
    from robofdc.errors import bad
    from robofdc.experiments.diagnose import (SPLITS, check_samples, check_time_base,
                                              config_schema, format_table3, run_diagnosis)
    from robofdc.params import check_choice

    # Validate everything before the (long) computation.
    kernel = check_choice("--kernel", args.kernel, KERNELS)
    split = check_choice("--split", args.split, SPLITS)
    samples = check_samples(args.samples)
    if args.out.exists() and not args.out.is_dir():
        raise bad("--out", "a directory", str(args.out))
    overrides = {"simulation": {"seed": args.seed}}
    scenario, sections = load_scenario(args.config, overrides, config_schema())
    settings = sections["diagnosis"]
    check_time_base(scenario, settings)

    def say(msg: str) -> None:
        sys.stderr.write(f"diagnose: {msg}\n")

    metrics = run_diagnosis(scenario, settings, samples=samples, split=split, kernel=kernel,
                            seed=scenario.simulation.seed, out_dir=args.out, progress=say,
                            gains=sections.get("observers"))
    print(format_table3(metrics))
    t = metrics["timings_s"]
    print(f"total {t['total_s']:.1f} s; outputs in {args.out}")
    return 0
