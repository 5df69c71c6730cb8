"""Default tolerances of the error-controlled integration (numba-free, so that a command
line can show them without loading the kernels)."""

#: default relative tolerance of the error-controlled integration
DEFAULT_RTOL = 1e-6
#: default absolute tolerance (SI units of each state component)
DEFAULT_ATOL = 1e-9
