"""The one numba decorator of the model's compiled kernels.

``error_model='numpy'``: divisions follow IEEE (inf/nan) instead of raising, which removes a
branch per division from the hot loops; the kernels check their inputs up front instead.
``cache=True`` keeps compiled code between runs (first import compiles, a few seconds).
"""
from numba import njit

kernel = njit(cache=True, error_model='numpy')
