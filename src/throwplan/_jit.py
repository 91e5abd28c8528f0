"""Compile options shared by the kernels.

The evaluation kernels take dozens of arrays (the model's constants, a workspace, the
outputs). Numba counts a reference to every array argument on entry and releases it on
exit; its pruning pass removes such pairs only in small functions, so in the kernels they
stay: about 230 atomic increments and as many decrements per call, a third of the time of
the optimiser's one-candidate evaluations. (Counted with ``gdb -batch -ex 'break
NRT_incref' -ex 'ignore 1 100000000' -ex run -ex 'info breakpoints' --args python ...``
over a script that calls ``run_kernel_in`` on one candidate 1 and 101 times: the
difference over 100; the share by sampling stacks with gdb while such a loop runs.) The kernels allocate nothing (their scratch comes in a
workspace), so they can run without Numba's runtime (``_nrt=False``), which has no
reference counts to keep: ``NO_RUNTIME``. A callee that does not set the option inherits
it, so everything such a kernel calls must be allocation-free too; Numba refuses to
compile otherwise ("NRT required but not enabled").

``_nrt`` is one of Numba's default target options (``numba.core.options.DefaultOptions``)
though not a documented one: where a Numba version lacks it, ``NO_RUNTIME`` is empty and
the kernels run with the runtime, as before.
"""

import numba as nb
from numba.core.options import DefaultOptions

NO_RUNTIME = {"_nrt": False} if hasattr(DefaultOptions, "_nrt") else {}
"""Keyword options of ``numba.njit`` for allocation-free kernels (see the module)."""


@nb.njit(cache=True, inline="always")
def copy_into(source, target):
    """target[:] = source for 1-D arrays of source's length, as a loop: without the runtime,
    Numba has no array-to-array slice assignment (it may need a temporary)."""
    for i in range(source.shape[0]):
        target[i] = source[i]
