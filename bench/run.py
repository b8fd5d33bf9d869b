"""robofdc benchmarks: one command, figures and ratios against baselines measured in the same run.

    make bench            # or: .venv/bin/python bench/run.py [--only NAME ...] [--quick]
    .venv/bin/python bench/run.py --only bench_rbf --dataset DIR/dataset.parquet

Prints every figure and writes ``bench/results.json``. Timings are medians of repeats;
these machines are noisy, so compare ratios measured in one run rather than absolute
numbers across runs.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

#: Benchmark modules in ``bench/`` with a ``run(report) -> report`` function.
SUITES = ("bench_dynamics", "bench_loop", "bench_fuzzy", "bench_observers", "bench_control",
          "bench_diagnosis")
#: Also selectable with ``--only``: the 1,000-run campaign takes most of an hour here;
#: the paper-scale Gaussian SVM needs a 2,000,000-sample data set (``--dataset``, or it
#: makes one: 10-25 minutes) and minutes of exact libsvm training.
OPTIONAL = ("bench_campaign", "bench_rbf")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", choices=SUITES + OPTIONAL,
                    help="run only these suites")
    ap.add_argument("--quick", action="store_true", help="smaller sizes (smoke run)")
    ap.add_argument("--out", type=Path, default=HERE / "results.json")
    ap.add_argument("--dataset", type=Path, help="a saved dataset.parquet for the suites "
                    "that take one (bench_rbf)")
    args = ap.parse_args(argv)
    report: dict = {"machine": {"python": platform.python_version(), "cpu": platform.processor(),
                                "platform": platform.platform(),
                                # other work on the machine, as uptime reports it
                                "load_avg_1_5_15_min_at_start": list(os.getloadavg()),
                                "cpus": os.cpu_count()},
                    "quick": bool(args.quick)}
    for name in args.only or SUITES:
        try:
            mod = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            print(f"[{name}] skipped: {exc}")
            continue
        t0 = time.perf_counter()
        print(f"[{name}]")
        names = mod.run.__code__.co_varnames
        kwargs = {"quick": True} if args.quick and "quick" in names else {}
        if args.dataset is not None and "dataset" in names:
            kwargs["dataset"] = str(args.dataset)
        report = mod.run(report, **kwargs)
        print(f"[{name}] done in {time.perf_counter() - t0:.1f} s")
    report["machine"]["load_avg_1_5_15_min_at_end"] = list(os.getloadavg())
    if args.out.exists():
        old = json.loads(args.out.read_text())
        old.update(report)
        report = old
    tmp = args.out.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(report, indent=2, sort_keys=True, default=float))
    tmp.replace(args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
