"""One BLAS thread for the planner's small linear algebra.

SLSQP's least-squares subproblems are a few dozen rows: OpenBLAS threads cost more than
they save there, and a different thread count changes the rounding, which the optimiser
amplifies into a different (equally valid) plan. Pinning one thread makes a seed give the
same plan in every process: a shell, a process pool, a Ray worker.
"""

from __future__ import annotations

from contextlib import AbstractContextManager
from functools import lru_cache

from threadpoolctl import ThreadpoolController


@lru_cache(maxsize=1)
def _controller() -> ThreadpoolController:
    return ThreadpoolController()


def single_threaded_blas() -> AbstractContextManager:
    """Context manager limiting every loaded BLAS to one thread (microseconds to enter)."""
    return _controller().limit(limits=1, user_api="blas")
