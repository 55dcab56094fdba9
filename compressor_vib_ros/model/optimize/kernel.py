"""The objective's compiled kernel: eq. 17 for a batch of designs at every order of every line.

One call solves ``[K_s - W_j^2 M + i W_j (C_s + w0_j G)] q = rhs_j`` (paper section 4.1, eq. 17,
with the rotor's gyroscopic matrix G at the running speed w0_j) for every design s and every
(line, order) j, without temporaries: complex 12x12 Gaussian elimination with partial pivoting.
"""
import numpy as np

from .._jit import inline_kernel, kernel


@inline_kernel
def _solve(a, q):
    """Solve ``a x = q`` in place (x -> q): Gaussian elimination with partial pivoting, complex."""
    n = a.shape[0]
    for p in range(n):  # forward elimination
        piv, best = p, abs(a[p, p])
        for r in range(p + 1, n):
            v = abs(a[r, p])
            if v > best:
                piv, best = r, v
        if piv != p:
            for col in range(p, n):
                a[p, col], a[piv, col] = a[piv, col], a[p, col]
            q[p], q[piv] = q[piv], q[p]
        inv = 1.0 / a[p, p]
        for r in range(p + 1, n):
            f = a[r, p] * inv
            if f != 0:
                for col in range(p + 1, n):
                    a[r, col] -= f * a[p, col]
                q[r] -= f * q[p]
    for p in range(n - 1, -1, -1):  # back substitution
        acc = q[p]
        for col in range(p + 1, n):
            acc -= a[p, col] * q[col]
        q[p] = acc / a[p, p]


@kernel
def harmonic_batch(k, c, mass, gyro, big_w, w0, rhs, gather, foot_rows, foot_loss, amp, ground):
    """Eq. 17 for every design s (k, c, foot_rows: (S, 12, 12), (S, 12, 12), (S, 3F, 12)) and every
    (line, order) j (big_w = W_j [rad/s], w0 = running speed [rad/s], rhs (J, 12) [N, N m]).

    Writes the housing-point amplitudes ``amp[s, j] = |gather q|`` [m] and the grommet forces'
    squared magnitude ``ground[s, j] = sum |(1 + i W_j c_f / k_f) rows_s q|^2`` [N^2].
    """
    n = k.shape[1]
    a = np.empty((n, n), dtype=np.complex128)
    q = np.empty(n, dtype=np.complex128)
    for s in range(k.shape[0]):
        for j in range(big_w.shape[0]):
            w = big_w[j]
            for r in range(n):
                for col in range(n):
                    a[r, col] = complex(k[s, r, col] - w * w * mass[r, col], w * (c[s, r, col] + w0[j] * gyro[r, col]))
                q[r] = rhs[j, r]
            _solve(a, q)
            for r in range(gather.shape[0]):
                acc = 0j
                for col in range(n):
                    acc += gather[r, col] * q[col]
                amp[s, j, r] = abs(acc)
            tot = 0.0
            for r in range(foot_rows.shape[1]):
                acc = 0j
                for col in range(n):
                    acc += foot_rows[s, r, col] * q[col]
                acc *= complex(1.0, w * foot_loss[r])
                tot += acc.real * acc.real + acc.imag * acc.imag
            ground[s, j] = tot
