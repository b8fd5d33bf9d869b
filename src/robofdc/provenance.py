"""What a run records about itself: package versions, git commit, peak memory.

Every command that writes metrics records the same block, :func:`provenance`:
``robofdc diagnose`` under ``metrics.json["provenance"]``, ``robofdc control`` under
``control_run.json["provenance"]`` and ``robofdc reproduce`` in
``metrics.json["run_info"]`` (with its wall times). These are the values that differ
between two runs with the same seed; :func:`split_timings` separates the wall times
from a metrics tree for the same reason.
"""

from __future__ import annotations

import dataclasses
import os
import platform
import resource
import subprocess
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

#: Packages whose versions are recorded.
VERSION_PACKAGES: tuple[str, ...] = ("robofdc", "numpy", "scipy", "pin", "numba",
                                     "scikit-learn", "matplotlib", "pyarrow", "tqdm")
#: Keys whose values are wall or CPU times (see :func:`split_timings`).
TIMING_KEYS: frozenset[str] = frozenset({"timings_s", "svm_fit_s", "svm_fit_cpu_s",
                                         "svm_predict_s", "fit_s", "predict_s"})


def peak_rss_mib() -> float:
    """Peak resident set size of this process (and waited-for children), MiB."""
    own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    kids = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    kib = max(own, kids)
    return kib / 1024.0 if sys.platform != "darwin" else kib / 2**20


def package_versions() -> dict[str, str]:
    """Installed versions of :data:`VERSION_PACKAGES` ("not installed" where missing)."""
    from importlib import metadata
    out = {}
    for name in VERSION_PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def git_commit(path: str | Path | None = None) -> str:
    """The commit of the git checkout holding ``path`` (default: this package;
    "unknown" outside one).

    A ``+dirty`` suffix marks uncommitted changes to tracked files.
    """
    where = Path(path) if path is not None else Path(__file__).resolve().parent
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=where, capture_output=True,
                              text=True, timeout=10)
        if head.returncode != 0:
            return "unknown"
        commit = head.stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=where, capture_output=True, text=True, timeout=10)
        return commit + ("+dirty" if dirty.returncode == 0 and dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def provenance() -> dict[str, Any]:
    """The provenance block every command's metrics record.

    Returns
    -------
    dict
        ``versions`` (:func:`package_versions`), ``git_commit`` (:func:`git_commit`),
        ``python``, ``platform``, ``cpu_count`` and ``peak_rss_mib`` (so far, MiB).
    """
    return {"versions": package_versions(), "git_commit": git_commit(),
            "python": sys.version.split()[0], "platform": platform.platform(),
            "cpu_count": os.cpu_count(), "peak_rss_mib": peak_rss_mib()}


def split_timings(obj: Any) -> tuple[Any, Any]:
    """Separate the wall-time entries (:data:`TIMING_KEYS`) from a metrics tree.

    Returns
    -------
    rest : same structure without the timing keys
    timings : nested dict of the removed entries (None when there were none)
    """
    if isinstance(obj, Mapping):
        rest, times = {}, {}
        for k, v in obj.items():
            if k in TIMING_KEYS:
                times[k] = v
                continue
            r, t = split_timings(v)
            rest[k] = r
            if t is not None:
                times[k] = t
        return rest, (times or None)
    return obj, None


def jsonable(obj: Any) -> Any:
    """``obj`` as plain JSON values: mappings with string keys, lists, numbers.

    NumPy arrays and scalars become lists and numbers, non-finite floats None,
    parameter dataclasses their :func:`robofdc.config.as_dict`, paths strings.
    """
    if isinstance(obj, Mapping):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        from robofdc.config import as_dict
        return jsonable(as_dict(obj))
    if isinstance(obj, Path):
        return str(obj)
    return obj
