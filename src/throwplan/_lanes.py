"""Lane blocks: the structure-of-arrays scratch that the batched kernels vectorise over.

A lane block is a flat float64 array of ``rows * LANES`` values holding the same
quantities for ``LANES`` independent evaluations (IK branches, or whole-motion samples):
quantity r of lane l is ``block[r * LANES + l]``. The lane functions
(:func:`throwplan.kinematics.jacobian.jacobian_lanes`,
:func:`throwplan.dynamics.rnea.rnea_lanes`, ...) take row offsets, are inlined where the
offsets are literals, and run every lane loop over all ``LANES`` lanes, so the loop
bounds and the distances between rows are constants the compiler sees. Each lane loop
then compiles to SIMD code, which the packed-instruction counts of the compiled kernels
show; the same arithmetic in a loop over evaluations stays scalar (a whole 6x6 solve or
RNEA pass per iteration, the vectoriser gives up). A lane that carries no evaluation
keeps a valid state (zeros at first, later a previous evaluation's values), so no NaN or
denormal enters the arithmetic.

Where a step has data-dependent work (a pivoting LU, a singular wrist) the lane loop
flags the lanes that need it and a scalar pass handles only those.
"""

LANES = 16
"""Evaluations per lane block: four iterations of 4-wide AVX2 per lane loop, and each of the
throw kernel's blocks (14-18 KB) fits the L1 cache. 16 rather than 32: the optimiser's
small batches (1 or 8 candidates, a quarter of their IK lanes used) pay for every lane of
a block, and large batches run as fast (``bench/bench_throw_model.py``,
``bench/bench_kinematics.py``: within the machine's noise of 32, 8 is slower)."""
