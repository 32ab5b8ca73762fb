"""One home for rotations: the SO(3) type every service uses (`so3`), its numba twins for
the 1 kHz kernels (`so3_kernel`) and the differentiable exponential of the body fit
(`so3_torch`)."""
