"""Test-suite settings: property-based tests draw the same examples on every run."""

import os
from pathlib import Path

from hypothesis import settings

settings.register_profile("robofdc", derandomize=True)
settings.load_profile("robofdc")


# ROBOFDC_COMPILE_PROFILE=DIR: each test process writes the numba compile time of every
# function it compiled (exclusive of the functions it called) to DIR/compile-<pid>.tsv.
# A cold cache makes numba compiling most of the suite's time: this says where it goes.
if os.environ.get("ROBOFDC_COMPILE_PROFILE"):
    import atexit
    import collections
    import time

    from numba.core import event

    _compile_s: dict = collections.defaultdict(float)

    class _CompileTimes(event.Listener):
        def __init__(self):
            self.stack = []

        def on_start(self, ev):
            d = ev.data.get("dispatcher")
            name = f"{d.py_func.__module__}.{d.py_func.__qualname__}" if d else "?"
            self.stack.append((name, time.perf_counter()))

        def on_end(self, ev):
            name, t0 = self.stack.pop()
            dt = time.perf_counter() - t0
            _compile_s[name] += dt
            if self.stack:
                _compile_s[self.stack[-1][0]] -= dt

    event.register("numba:compile", _CompileTimes())

    @atexit.register
    def _write_compile_profile():
        out = Path(os.environ["ROBOFDC_COMPILE_PROFILE"]) / f"compile-{os.getpid()}.tsv"
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text("".join(f"{s:.3f}\t{k}\n" for k, s in
                               sorted(_compile_s.items(), key=lambda kv: -kv[1])))
