"""Derived seeds: one integer seed per (seed, key) pair.

Every random draw of robofdc comes from one user seed (``docs/architecture.md``,
"Randomness"). Stages that need a seed of their own -- the noise of a batch of runs,
the network's training runs, a solver -- take ``sub_seed(seed, key...)``: a function of
the seed and the key only, so that adding a stage does not change the draws of another.
"""

from __future__ import annotations

import numpy as np


def sub_seed(seed: int, *key: int) -> int:
    """The seed of stage ``key`` under ``seed``, in ``[0, 2**63 - 1)``.

    Parameters
    ----------
    seed : int
        The user's seed (>= 0).
    *key : int
        Integers naming the stage (e.g. ``5, chunk_index``).

    Returns
    -------
    int
        First word of ``numpy.random.SeedSequence([seed, *key])``, modulo ``2**63 - 1``.
    """
    return int(np.random.SeedSequence([seed, *key]).generate_state(1, dtype=np.uint64)[0]
               % (2**63 - 1))
