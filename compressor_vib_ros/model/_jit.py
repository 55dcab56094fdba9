"""The numba decorators of the model's compiled kernels.

``error_model='numpy'``: divisions follow IEEE (inf/nan) instead of raising, which removes a
branch per division from the hot loops; the kernels check their inputs up front instead.
``cache=True`` keeps compiled code between runs (first import compiles, a few seconds).

Two more for the time-domain kernel's hot loops (measured: 2.4x on the shaft pass each):

* :data:`inline_kernel` -- small functions called at every step (table look-ups, the shaft
  equation, the RK4 step). numba links a called kernel as a separate function and LLVM declines
  to inline one that takes arrays (each is a dozen scalar arguments), so every call would pass
  them on the stack; ``inline='always'`` inlines at numba's IR level instead.
* :data:`loop_kernel` -- loops that allocate nothing, compiled without numba's reference
  counting (``_nrt=False``). With NRT, every inlined call increfs and decrefs each array it is
  given (atomic operations through function calls that serialise the loop) wherever the
  callee branches; without it the loop is plain arithmetic. Such a kernel must not create arrays.
"""
from numba import njit

kernel = njit(cache=True, error_model='numpy')
inline_kernel = njit(cache=True, error_model='numpy', inline='always')
loop_kernel = njit(cache=True, error_model='numpy', _nrt=False)
