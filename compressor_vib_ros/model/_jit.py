"""The numba decorators of the model's compiled kernels.

``error_model='numpy'``: divisions follow IEEE (inf/nan) instead of raising, which removes a
branch per division from the hot loops; the kernels check their inputs up front instead.
``cache=True`` keeps compiled code between runs (first import compiles, a few seconds).

Two more for the time-domain kernel's hot loops (shaft pass measured 395 -> 179 ns/step with
the first, -> 78 with both):

* :data:`inline_kernel` -- small functions called at every step (table look-ups, the shaft
  equation, the RK4 step). numba links a called kernel as a separate function and LLVM declines
  to inline one that takes arrays (each is a dozen scalar arguments), so every call would pass
  them on the stack; ``inline='always'`` inlines at numba's IR level instead.
* :data:`loop_kernel` -- loops that allocate nothing, compiled without numba's reference
  counting (``_nrt=False``). With NRT, every inlined call increfs and decrefs each array it is
  given (atomic operations through function calls that serialise the loop) wherever the
  callee branches; without it the loop is plain arithmetic. Such a kernel must not create arrays.
  ``_nrt`` is a private numba option (present in numba 0.59 to 0.68 at least).

numba's on-disk cache checks only the caller's own source file, and callees are compiled into
their callers: after editing a helper in another module, clear ``__pycache__`` (this was
already so before the inlining).
"""
from numba import njit

kernel = njit(cache=True, error_model='numpy')
inline_kernel = njit(cache=True, error_model='numpy', inline='always')
loop_kernel = njit(cache=True, error_model='numpy', _nrt=False)
