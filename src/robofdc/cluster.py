"""The Dask cluster of a command that spreads its work (``robofdc campaign``,
``robofdc diagnose --scheduler``).

``--scheduler`` takes the address of a running scheduler (``tcp://host:port``: the
cluster is used as it is and left running; its workers must have robofdc installed and
see the output directory at the same path) or ``local:N``: the command starts its own
:class:`dask.distributed.LocalCluster` of ``N`` worker processes with one thread each
(the numba kernels hold the GIL, so threads would not run in parallel) and stops it at
the end. Dask is imported only when a cluster is used.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator
from contextlib import contextmanager

from robofdc.errors import bad

#: ``--scheduler local:N``: a LocalCluster of ``N`` single-thread worker processes.
LOCAL_PREFIX = "local:"
#: The most workers of a LocalCluster.
MAX_LOCAL_WORKERS = 4096


def local_workers(scheduler: str, flag: str = "--scheduler") -> int | None:
    """Worker count of ``local:N``, or None for a scheduler address.

    Raises ``ConfigError`` for an empty value, one with spaces, or a ``local:`` whose
    count is not an integer in ``[1, 4096]``.
    """
    text = scheduler.strip() if isinstance(scheduler, str) else ""
    if not text or any(c.isspace() for c in text):
        raise bad(flag, "a scheduler address such as tcp://127.0.0.1:8786, or local:N",
                  scheduler)
    if not text.startswith(LOCAL_PREFIX):
        return None
    count = text[len(LOCAL_PREFIX):]
    if not count.isdigit() or not 1 <= int(count) <= MAX_LOCAL_WORKERS:
        raise bad(flag, f"local:N with N worker processes, 1 <= N <= {MAX_LOCAL_WORKERS}",
                  scheduler)
    return int(count)


@contextmanager
def dask_client(scheduler: str | None, workers: int = 2,
                flag: str = "--scheduler") -> Iterator:
    """A :class:`dask.distributed.Client`, closed (with its LocalCluster) on exit.

    Parameters
    ----------
    scheduler : str, optional
        Address of a running scheduler, or ``local:N``; None: a LocalCluster of
        ``workers`` processes.
    workers : int
        Worker processes of the LocalCluster when ``scheduler`` is None.
    flag : str
        The option named in errors (an unreachable address is a ``ConfigError``).
    """
    from dask.distributed import Client, LocalCluster
    n = workers if scheduler is None else local_workers(scheduler, flag)
    cluster = None
    if n is None:
        try:
            client = Client(scheduler.strip(), timeout="20s")
        except (OSError, TimeoutError) as exc:
            raise bad(flag, "the address of a running Dask scheduler",
                      f"{scheduler} ({exc.__class__.__name__})") from None
    else:
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=":0", silence_logs=logging.ERROR)
        client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
