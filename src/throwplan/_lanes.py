"""Lane blocks: the structure-of-arrays scratch that the batched kernels vectorise over.

A lane block is a flat float64 array of ``rows * LANES`` values holding the same
quantities for ``LANES`` independent evaluations (IK branches, or whole-motion samples):
quantity r of lane l is ``block[r * LANES + l]``. The lane functions
(:func:`throwplan.kinematics.jacobian.jacobian_lanes`,
:func:`throwplan.dynamics.rnea.rnea_lanes`, ...) take row offsets and are inlined where
the offsets are literals, and every lane loop runs over all ``LANES`` lanes. The loop
bounds and the distances between rows are then compile-time constants, so LLVM proves
that the rows do not overlap and compiles each lane loop to SIMD code, with no runtime
alias checks. A lane that carries no evaluation holds zeros (a valid state: no NaN or
denormal enters the arithmetic).

Written per evaluation the same arithmetic is scalar code; on this layout it runs about
four times faster (``bench/bench_throw_model.py``).
"""

LANES = 32
"""Evaluations per lane block: eight iterations of 4-wide AVX2 per lane loop, and the
throw kernel's blocks stay in the L1 cache."""
