"""Fixed-step time-domain simulation of shaft + kit + housing (paper section 4.2).

Explicit state (Drake-style): ``SimState`` holds the step counter, the shaft's (beta, w, alpha),
the structural state ``x = [q; q'; xi]`` (q, q' the 12 DOFs, xi the hysteretic links'
internal variables, :mod:`damping`) and the current kit load ``u``. Inputs (motor
on/off, the drive frequency) are attributes of :class:`Simulator` and take effect at the next
step; the drive frequency may also be a linear ramp (:meth:`Simulator.ramp_line`), which the
kernel follows per step (no block restart). :meth:`Simulator.step` advances any number of whole
steps and returns a :class:`Block`; stepping in blocks of any size gives bit-identical results to
one long run.

Per step of ``h = 1 / internal_rate``:

1. the shaft (eq. 10) advances by classical RK4, as in the paper; the kit's small motion does
   not feed back into it (linear-vibration assumption);
2. the kit load ``u = A(beta) w^2 + B(beta) alpha`` is evaluated at the new step, plus a worn
   bearing's random force if there is one (a function of the seed and the step number);
3. the linear 12-DOF structure (eq. 8) with its internal variables advances *exactly* for a
   load that is linear over the step (first-order hold): ``x+ = Phi x + Ga u_n + Gb u_n+1`` with
   ``Phi = expm(A_c h)``; the gyroscopic moment ``-Omega x I_R w z`` and an intermittent contact's
   force (kit <-> housing, if there is one) are added to the load, held over the step: the
   contact's from the state at the step start (see :class:`Simulator` for its accuracy), the
   gyroscopic moment at its mid-step value extrapolated from this and the previous step,
   ``1.5 g_n - 0.5 g_n-1`` (second order; ``g_n`` alone is first order and moved the 2x amplitude
   of a small axis by 0.13 % when the step was halved).

The compiled loop (:func:`_advance`) works in chunks of ``CHUNK`` steps, each in passes that
give the same numbers as one fused loop would: the shaft and kit load for the whole chunk (a
latency-bound chain), then the structure (vectorised over the modes), then the fast outputs
from the stored modal states (vectorised over the steps) and the decimated states (vectorised
over the components). Every value is computed by the same operations whatever the chunk or
block boundaries, so the results do not depend on them.

Optionally the shaft speed is prescribed (``prescribed_speed``): beta = w t, alpha = 0 -- the
paper's eq. 9 assumption, for comparison with ``harmonic_response(constant_speed=True)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import crank_tables, gas_cycle, kinematics, line, motor, snapshot
from . import crank_tables as tab
from ._jit import inline_kernel, kernel, loop_kernel
from .bearing_noise import bearing_noise, bearing_noise_terms, noise_key
from .gas_cycle import N_GAS
from .params import Compressor
from .propagator import (
    N_SEGMENTS,
    RSEG_CONTACT,
    RSEG_D,
    RSEG_E,
    RSEG_EC,
    RSEG_EG,
    RSEG_OMEGA,
    RSEG_PX,
    RSEG_QP,
    RSEG_Z,
    SEG_CONTACT,
    SEG_DI,
    SEG_DR,
    SEG_E,
    SEG_EC,
    SEG_EG,
    SEG_OMEGA,
    SEG_PX,
    SEG_QP,
    SEG_ZI,
    ModalPropagator,
)
from .shaft import N_LINE, line_point, shaft_step, slope
from .suspension import KIT, Structure, assemble

N_STATE = 24  # the physical structural state [q; q'] outputs and recorded states refer to
# The contact array: [on, gap [m], stiffness [N/m], damping [N s/m], both sides]; the bearing-noise
# array: [gain [N s/rad], bearing x, y, z [m]].
C_ON, C_GAP, C_K, C_C, C_BOTH = range(5)
CHUNK = 512  # steps per pass of the compiled loop (its scratch arrays stay in cache)
SHAFT_FIELDS = ('beta', 'w', 'alpha', 'motor_torque')


def state_space(structure: Structure) -> tuple[np.ndarray, np.ndarray]:
    """Continuous first-order matrices: x' = A x + B u, x = [q; q'; internal variables of the
    hysteretic links] (:func:`damping.state_space`), u = kit load (6).
    """
    return structure.state_space()


@dataclass
class SimState:
    """Everything that evolves: step counter, shaft, trapped gas and the structure.

    ``zt`` is the structure's modal state in the simulator's basis (see
    :class:`ModalPropagator`); :attr:`Simulator.x` gives the physical ``[q; q']``.
    """

    step: int = 0
    beta: float = 0.0
    w: float = 0.0
    alpha: float = 0.0
    gas_c: float = 0.0
    zt: np.ndarray = field(default_factory=lambda: np.zeros(12, dtype=complex))
    u: np.ndarray = field(default_factory=lambda: np.zeros(6))
    gyro: np.ndarray = field(default_factory=lambda: np.zeros(2))  # the previous step's g [N m]

    def copy(self) -> 'SimState':
        return SimState(
            self.step,
            self.beta,
            self.w,
            self.alpha,
            self.gas_c,
            self.zt.copy(),
            self.u.copy(),
            self.gyro.copy(),
        )


@dataclass(frozen=True)
class Block:
    """Results of ``n`` steps: samples are indexed by step number ``index`` (t = index h).

    ``shaft`` (n x 4): beta [rad], w [rad/s], alpha [rad/s^2], motor torque [N m];
    ``fast`` (n x n_fast): the simulator's fast outputs; ``states`` (k x 24): x at the steps
    in ``state_index`` (multiples of ``state_decimation``).
    """

    index: np.ndarray
    shaft: np.ndarray
    fast: np.ndarray
    state_index: np.ndarray
    states: np.ndarray

    @staticmethod
    def concatenate(blocks: list['Block']) -> 'Block':
        """One block from consecutive blocks."""
        return Block(
            *(
                np.concatenate([getattr(b, f) for b in blocks])
                for f in ('index', 'shaft', 'fast', 'state_index', 'states')
            )
        )


@inline_kernel
def kit_load(beta, w, alpha, table, out, k):
    """Kit load u = A(beta) w^2 + B(beta) alpha [N, N m] from the crank table into column ``k``
    of ``out`` (6, n) (a column index rather than a column view: a view per step is a
    reference-counted object).
    """
    i, dx = tab.locate(beta, table)
    for j in range(6):
        out[j, k] = (
            tab.value(table, i, dx, tab.LOAD_A + j) * w * w
            + tab.value(table, i, dx, tab.LOAD_B + j) * alpha
        )


@inline_kernel
def load_at(step, beta, w, alpha, table, noise, key, out, k):
    """Kit load [N, N m] at global ``step`` into column ``k`` of ``out`` (6, n): the mechanism's
    plus a worn bearing's noise.
    """
    kit_load(beta, w, alpha, table, out, k)
    if noise[0] != 0.0:
        bearing_noise(step, w, noise, key, out, k)


@inline_kernel
def _retuned(op, line_hz, poles):
    """The line point ``op`` (10-tuple, :func:`shaft.line_point`) at the drive frequency
    ``line_hz`` [Hz]: the synchronous speed and its inverse follow, the curve's other constants
    stay (the drive model, :mod:`.line`); the same operations as :func:`motor.operating_point`.
    """
    w_s = line.synchronous_speed(line_hz, poles)
    return (op[0], w_s, 1.0 / w_s, op[3], op[4], op[5], op[6], op[7], op[8], op[9])


@loop_kernel
def _shaft_pass(
    c, h, st, prescribed, w_fixed, op, drive, table, g, step1, noise, key, wh, uh, out_shaft
):
    """Shaft and kit load over ``c`` steps from st = [beta, w, alpha, gas_c] (updated in place).

    ``op`` is the line point at the first step's start, ``drive`` = [ramp start step, start
    frequency [Hz], slope [Hz per step], end frequency [Hz], poles] the drive frequency
    (:func:`line.ramp_value`): with a nonzero slope the line point follows it at every step's
    middle and end. Writes w and u at the end of step i (global step ``step1 + i``) to
    ``wh[i + 1]``, ``uh[:, i + 1]`` and the shaft outputs [beta, w, alpha, T_m] to
    ``out_shaft[i]``.
    """
    beta, w, alpha, gas_c = st[0], st[1], st[2], st[3]
    # The small parameter vectors as tuples: a tuple is a value, an array a reference-counted
    # object that numba increfs and decrefs around every inlined call that branches (-18 % time)
    if op.shape[0] != N_LINE or g.shape[0] != N_GAS or drive.shape[0] != 5:
        raise ValueError(
            '_shaft_pass: the line point, gas vector or drive changed length; update the tuples'
        )
    op = (op[0], op[1], op[2], op[3], op[4], op[5], op[6], op[7], op[8], op[9])
    g = (g[0], g[1], g[2], g[3], g[4], g[5])
    anchor, f0, slope, f1, poles = drive[0], drive[1], drive[2], drive[3], drive[4]
    if slope != 0.0:  # at the chunk's start (a later chunk of the block: not the block's op)
        op = _retuned(op, line.ramp_value(f0, slope, f1, float(step1 - 1) - anchor), poles)
    op_mid, op_end = op, op
    for i in range(c):
        if prescribed:
            beta, w, alpha, torque = beta + w_fixed * h, w_fixed, 0.0, 0.0
        else:
            if slope != 0.0:
                j = (
                    float(step1 + i - 1) - anchor
                )  # steps since the ramp's start, at this step's start
                op_mid = _retuned(op, line.ramp_value(f0, slope, f1, j + 0.5), poles)
                op_end = _retuned(op, line.ramp_value(f0, slope, f1, j + 1.0), poles)
            beta, w, alpha, gas_c = shaft_step(
                beta, w, alpha, gas_c, h, table, op, op_mid, op_end, g
            )
            op = op_end
            num, den = motor.torque_fraction(w, op)
            torque = num / den
        load_at(step1 + i, beta, w, alpha, table, noise, key, uh, i + 1)
        wh[i + 1] = w
        out_shaft[i, 0], out_shaft[i, 1], out_shaft[i, 2], out_shaft[i, 3] = beta, w, alpha, torque
    st[0], st[1], st[2], st[3] = beta, w, alpha, gas_c


@inline_kernel
def _row_pair_terms(wk, k, rows, terms):
    """Per-mode terms of Re(Cm zt) for the two rows of Cm in segments ``rows``..``rows + 3``
    (Re, Im, Re, Im) into segments ``terms``, ``terms + 1``.

    An element-wise loop, vectorised over the modes; :func:`_segment_sum` adds them up.
    """
    zi, px, py = SEG_ZI * k, terms * k, (terms + 1) * k
    cxr, cxi, cyr, cyi = rows * k, (rows + 1) * k, (rows + 2) * k, (rows + 3) * k
    for j in range(k):
        wk[px + j] = wk[cxr + j] * wk[j] - wk[cxi + j] * wk[zi + j]
        wk[py + j] = wk[cyr + j] * wk[j] - wk[cyi + j] * wk[zi + j]


@inline_kernel
def _real_views(wk, kc, kr):
    """The real block's segments (RSEG_*) as N_RSEGMENTS separate 1-D views of ``wk``.

    Loops over views vectorise; the same loops over offsets into ``wk`` do not (LLVM cannot
    prove that offsets rb + s kr do not overlap), measured 225 vs 35 ns per step for 48 modes.
    """
    rb = N_SEGMENTS * kc
    return (
        wk[rb : rb + kr],
        wk[rb + kr : rb + 2 * kr],
        wk[rb + 2 * kr : rb + 3 * kr],
        wk[rb + 3 * kr : rb + 4 * kr],
        wk[rb + 4 * kr : rb + 5 * kr],
        wk[rb + 5 * kr : rb + 6 * kr],
        wk[rb + 6 * kr : rb + 7 * kr],
        wk[rb + 7 * kr : rb + 8 * kr],
        wk[rb + 8 * kr : rb + 9 * kr],
        wk[rb + 9 * kr : rb + 10 * kr],
        wk[rb + 10 * kr : rb + 11 * kr],
        wk[rb + 11 * kr : rb + 12 * kr],
        wk[rb + 12 * kr : rb + 13 * kr],
        wk[rb + 13 * kr : rb + 14 * kr],
        wk[rb + 14 * kr : rb + 15 * kr],
        wk[rb + 15 * kr : rb + 16 * kr],
        wk[rb + 16 * kr : rb + 17 * kr],
        wk[rb + 17 * kr : rb + 18 * kr],
        wk[rb + 18 * kr : rb + 19 * kr],
    )


@inline_kernel
def _real_rows(rows, k):
    """The two rows ``Cm zt`` over the ``k`` real modes, ``rows`` = (zt, Cm row x, Cm row y,
    scratch x, scratch y) as views (:func:`_row_views`).
    """
    z, cx, cy, px, py = rows
    for j in range(k):
        px[j] = cx[j] * z[j]
        py[j] = cy[j] * z[j]
    return _segment_sum(px, 0, k), _segment_sum(py, 0, k)


@inline_kernel
def _segment_sum(wk, start, k):
    """Sum of the ``k`` values from ``start`` of the work vector in LANES = 4 interleaved
    partial sums.

    The partial sums shorten the structure pass's dependency chain from one add per mode to
    one per four.
    """
    a0, a1, a2, a3 = 0.0, 0.0, 0.0, 0.0
    for q in range(k // 4):
        j = start + 4 * q
        a0 += wk[j]
        a1 += wk[j + 1]
        a2 += wk[j + 2]
        a3 += wk[j + 3]
    return (a0 + a1) + (a2 + a3)


@inline_kernel
def _load_product(wk, k, seg, j, u0, u1, u2, u3, u4, u5):
    """Row j of the 6-column matrix in segments seg..seg+5 of the work vector, times u."""
    return (
        wk[seg * k + j] * u0
        + wk[(seg + 1) * k + j] * u1
        + wk[(seg + 2) * k + j] * u2
        + wk[(seg + 3) * k + j] * u3
        + wk[(seg + 4) * k + j] * u4
        + wk[(seg + 5) * k + j] * u5
    )


@inline_kernel
def _row_views(rv, rseg, rscratch):
    """The five real-block views :func:`_real_rows` reads for the rows in real segments ``rseg``:
    a tuple of five rather than all of ``rv``, since numba reference-counts every array an
    inlined call is given (per step, per array).
    """
    return rv[RSEG_Z], rv[rseg], rv[rseg + 1], rv[rscratch], rv[rscratch + 1]


@inline_kernel
def _modal_rows(wk, kc, seg, scratch, rows, kr):
    """The two rows ``Re(Cm zt)`` whose Cm sits in complex segments ``seg``.. and, for the real
    modes, in the views ``rows`` (:func:`_row_views`; scratch segments for the per-mode terms),
    complex modes then real ones.
    """
    _row_pair_terms(wk, kc, seg, scratch)
    ra, rb = _real_rows(rows, kr)
    return _segment_sum(wk, scratch * kc, kc) + ra, _segment_sum(wk, (scratch + 1) * kc, kc) + rb


@inline_kernel
def _row_dot6(m, r, u0, u1, u2, u3, u4, u5):
    """Row r of the 6-column matrix m times u = (u0..u5)."""
    return m[r, 0] * u0 + m[r, 1] * u1 + m[r, 2] * u2 + m[r, 3] * u3 + m[r, 4] * u4 + m[r, 5] * u5


@inline_kernel
def contact_law(closure, speed, contact):
    """Contact force [N] on the kit along the normal (the housing gets its opposite).

    ``closure`` [m] is the kit-minus-housing motion of the point along the normal, ``speed``
    [m/s] its rate; beyond the gap (either side if ``contact[C_BOTH]``) the penetration p gives
    ``k p + c p'`` pushing the bodies apart, never pulling (clamped at zero).
    """
    side = -1.0 if contact[C_BOTH] != 0.0 and closure < 0.0 else 1.0
    p = side * closure - contact[C_GAP]
    if p <= 0.0:
        return 0.0
    return -side * max(0.0, contact[C_K] * p + contact[C_C] * side * speed)


@inline_kernel
def _contact_force(wk, kc, rows, kr, cd, contact, uh, i):
    """Contact force [N] from zt in ``wk`` and the load u_i: closure and speed are
    ``Re(Cm_c zt) + cd u_i``, the closure predicted half a step ahead (see :class:`Simulator`);
    ``rows``: the contact rows' real views.
    """
    closure, speed = _modal_rows(wk, kc, SEG_CONTACT, SEG_QP, rows, kr)
    u0, u1, u2, u3, u4, u5 = uh[0, i], uh[1, i], uh[2, i], uh[3, i], uh[4, i], uh[5, i]
    closure += _row_dot6(cd, 0, u0, u1, u2, u3, u4, u5)
    speed += _row_dot6(cd, 1, u0, u1, u2, u3, u4, u5)
    return contact_law(closure, speed, contact)


@inline_kernel
def _add_held(wk, kc, z, ec, kr, f):
    """Zt += Ec f: the contact force f [N] held over the step (``z``, ``ec``: the real block's
    zt and Ec views).
    """
    zi, er, ei = SEG_ZI * kc, SEG_EC * kc, (SEG_EC + 1) * kc
    for j in range(kc):
        wk[j] += wk[er + j] * f
        wk[zi + j] += wk[ei + j] * f
    for j in range(kr):
        z[j] += ec[j] * f


@inline_kernel
def _gyro(wk, kc, rows, kr, om_d, uh, i, spin_i):
    """Gyroscopic moment (x, y) [N m] on the kit, ``I_R w (-Omega_y, Omega_x)``, from the modal
    state in ``wk`` (``rows``: the omega rows' real views), the load u_i and ``spin_i = I_R w_i``.
    """
    om_x, om_y = _modal_rows(wk, kc, SEG_OMEGA, SEG_PX, rows, kr)
    u0, u1, u2, u3, u4, u5 = uh[0, i], uh[1, i], uh[2, i], uh[3, i], uh[4, i], uh[5, i]
    om_x += _row_dot6(om_d, 0, u0, u1, u2, u3, u4, u5)
    om_y += _row_dot6(om_d, 1, u0, u1, u2, u3, u4, u5)
    return -spin_i * om_y, spin_i * om_x


@loop_kernel
def _structure_pass(c, kc, kr, wk, spin, uh, om_d, contact, cd, fh, keep_gyro, gh, hist, st):
    """Modal structure over ``c`` steps: ``zt+ = d zt + E u_n + Eg (1.5 g_n - 0.5 g_n-1) + Ec f_n``
    in ``wk`` (``kc`` complex modes, then ``kr`` real ones, both padded).

    The gyroscopic moment ``g = -Omega x I_R w z = I_R w (-Omega_y, Omega_x)`` [N m] uses the
    kit's angular velocity ``Omega = Re(Cm_omega zt) + om_d u_n`` [rad/s] and ``spin[i] = I_R w_n``
    at the step start (``spin`` has c + 1 values); ``g_n-1`` comes in and goes out in
    ``st[4:6]``; with ``keep_gyro`` g is written to ``gh[:, i + 1]`` after step i, for the
    outputs' direct term. All modal data live in the one
    array ``wk`` (segments SEG_*), which lets LLVM vectorise the update over the modes without
    run-time alias checks. With a contact
    (``contact[C_ON]``) the force ``f_n`` [N] of :func:`_contact_force` at the step start is
    held over the step and written to ``fh[i]`` (``fh[i + 1]`` after step i); without one
    nothing of it runs. Writes [Re zt_c; Im zt_c; zt_r] after step i to ``hist[:, i]``.
    """
    zi, dr, di, egx, egy = SEG_ZI * kc, SEG_DR * kc, SEG_DI * kc, SEG_EG * kc, (SEG_EG + 1) * kc
    egxi, egyi = (SEG_EG + 2) * kc, (SEG_EG + 3) * kc
    rv = _real_views(wk, kc, kr)
    rz, rd, regx, regy = rv[RSEG_Z], rv[RSEG_D], rv[RSEG_EG], rv[RSEG_EG + 1]
    re0, re1, re2, re3, re4, re5 = (
        rv[RSEG_E],
        rv[RSEG_E + 1],
        rv[RSEG_E + 2],
        rv[RSEG_E + 3],
        rv[RSEG_E + 4],
        rv[RSEG_E + 5],
    )
    omega_rows, contact_rows = (
        _row_views(rv, RSEG_OMEGA, RSEG_PX),
        _row_views(rv, RSEG_CONTACT, RSEG_QP),
    )
    rec = rv[RSEG_EC]
    on = contact[C_ON] != 0.0
    if on:
        fh[0] = _contact_force(wk, kc, contact_rows, kr, cd, contact, uh, 0)
    gyro_x, gyro_y = _gyro(wk, kc, omega_rows, kr, om_d, uh, 0, spin[0])
    prev_x, prev_y = st[4], st[5]
    for i in range(c):
        u0, u1, u2, u3, u4, u5 = uh[0, i], uh[1, i], uh[2, i], uh[3, i], uh[4, i], uh[5, i]
        held_x, held_y = 1.5 * gyro_x - 0.5 * prev_x, 1.5 * gyro_y - 0.5 * prev_y
        for j in range(kc):
            fr = _load_product(wk, kc, SEG_E, j, u0, u1, u2, u3, u4, u5)
            fi = _load_product(wk, kc, SEG_E + 6, j, u0, u1, u2, u3, u4, u5)
            zr_j, zi_j = wk[j], wk[zi + j]
            wk[j] = (wk[dr + j] * zr_j - wk[di + j] * zi_j + fr) + (
                wk[egx + j] * held_x + wk[egy + j] * held_y
            )
            wk[zi + j] = (wk[dr + j] * zi_j + wk[di + j] * zr_j + fi) + (
                wk[egxi + j] * held_x + wk[egyi + j] * held_y
            )
        for j in range(kr):
            f = re0[j] * u0 + re1[j] * u1 + re2[j] * u2 + re3[j] * u3 + re4[j] * u4 + re5[j] * u5
            rz[j] = (rd[j] * rz[j] + f) + (regx[j] * held_x + regy[j] * held_y)
        if on:
            if fh[i] != 0.0:
                _add_held(wk, kc, rz, rec, kr, fh[i])
            fh[i + 1] = _contact_force(wk, kc, contact_rows, kr, cd, contact, uh, i + 1)
        prev_x, prev_y = gyro_x, gyro_y
        gyro_x, gyro_y = _gyro(
            wk, kc, omega_rows, kr, om_d, uh, i + 1, spin[i + 1]
        )  # for the next step
        if keep_gyro:
            gh[0, i + 1], gh[1, i + 1] = gyro_x, gyro_y
        for j in range(2 * kc):
            hist[j, i] = wk[j]
        for j in range(kr):
            hist[2 * kc + j, i] = rz[j]
    st[4], st[5] = prev_x, prev_y


@inline_kernel
def _load_part(dm, r, uh, i):
    """Dm[r] . u_i+1 (the load part of output row r after step i)."""
    return (
        dm[r, 0] * uh[0, i + 1]
        + dm[r, 1] * uh[1, i + 1]
        + dm[r, 2] * uh[2, i + 1]
        + dm[r, 3] * uh[3, i + 1]
        + dm[r, 4] * uh[4, i + 1]
        + dm[r, 5] * uh[5, i + 1]
    )


@inline_kernel
def _modal_part(cr, r, m, h0, h1, h2, h3):
    """Cr[r, m:m + 4] . (h0, h1, h2, h3), summed pairwise."""
    return (cr[r, m] * h0 + cr[r, m + 1] * h1) + (cr[r, m + 2] * h2 + cr[r, m + 3] * h3)


@loop_kernel
def _output_pass(c, cr, dm, hist, uh, acc, out, i0):
    """``out[i0 + i, r] = Cr[r] . hist[:, i] + Dm[r] . u_i+1`` for the chunk's ``c`` steps.

    Vectorised over the steps; three rows share each sweep over four history rows (``acc`` is
    3 x c scratch), the last group repeating the last row when the count is not a multiple of 3.
    Every value is the same sum in the same order whatever its group.
    """
    last = cr.shape[0] - 1
    for r0 in range(0, last + 1, 3):
        r1, r2 = min(r0 + 1, last), min(r0 + 2, last)
        for i in range(c):
            acc[0, i] = _load_part(dm, r0, uh, i)
            acc[1, i] = _load_part(dm, r1, uh, i)
            acc[2, i] = _load_part(dm, r2, uh, i)
        for q in range(cr.shape[1] // 4):
            m = 4 * q
            for i in range(c):
                h0, h1, h2, h3 = hist[m, i], hist[m + 1, i], hist[m + 2, i], hist[m + 3, i]
                acc[0, i] += _modal_part(cr, r0, m, h0, h1, h2, h3)
                acc[1, i] += _modal_part(cr, r1, m, h0, h1, h2, h3)
                acc[2, i] += _modal_part(cr, r2, m, h0, h1, h2, h3)
        for i in range(c):
            out[i0 + i, r0], out[i0 + i, r1], out[i0 + i, r2] = acc[0, i], acc[1, i], acc[2, i]


@loop_kernel
def _add_feedthrough(c, dc, fh, out, i0):
    """``out[i0 + i, r] += dc[r] f_i+1``: the contact force's direct term in each output row."""
    for i in range(c):
        for r in range(dc.shape[0]):
            out[i0 + i, r] += dc[r] * fh[i + 1]


@loop_kernel
def _add_gyro_feedthrough(c, dg, gh, out, i0):
    """``out[i0 + i, r] += dg[r] . g_i+1``: the gyroscopic moment's direct term in each output
    row (nonzero for kit points only).
    """
    for i in range(c):
        for r in range(dg.shape[0]):
            out[i0 + i, r] += dg[r, 0] * gh[0, i + 1] + dg[r, 1] * gh[1, i + 1]


@loop_kernel
def _gather_pass(first, c, dec, hist, uh, sel_hist, sel_uh):
    """Copy the chunk's steps ``first, first + dec, ...`` (< c) from ``hist``, ``uh`` to the
    front of ``sel_hist``, ``sel_uh`` in the layout :func:`_output_pass` reads; returns their
    number.
    """
    count = 0
    for i in range(first, c, dec):
        for m in range(hist.shape[0]):
            sel_hist[m, count] = hist[m, i]
        for j in range(6):
            sel_uh[j, count + 1] = uh[j, i + 1]
        count += 1
    return count


@kernel
def _advance(
    n,
    h,
    st,
    kc,
    kr,
    wk,
    u,
    op,
    drive,
    prescribed,
    w_fixed,
    i_rotor,
    table,
    g,
    noise,
    key,
    om_d,
    contact,
    gyro_d,
    fast,
    states,
    dec,
    step0,
    out_shaft,
    out_fast,
    out_states,
):
    """Compiled loop: ``n`` steps in chunks of CHUNK (see the module docstring).

    st = [beta, w, alpha, gas_c, g_n-1 (x, y)], the work vector ``wk`` (with the modal state) and
    the load u are updated in place; ``op`` and ``drive`` the line point and drive frequency (see
    :func:`_shaft_pass`); ``noise`` and ``key`` drive the bearing noise (see
    :func:`bearing_noise`), ``contact`` = (contact array, cd, dc) the contact (see
    :func:`_structure_pass`; dc its direct term in the fast outputs), ``gyro_d`` = (flag, dg) the
    gyroscopic moment's direct term in the fast outputs (kit points); ``fast`` and ``states`` are
    (Cr, Dm) output matrices from :meth:`ModalPropagator.real_output`: the states are the identity
    output at the recorded steps, gathered first. The per-step scratch rows are CHUNK + 8 long: a
    stride of a multiple of 4 KiB would put a step's values in one L1 set.
    """
    width = CHUNK + 8
    wh, uh, spin, fh = np.empty(width), np.empty((6, width)), np.empty(width), np.zeros(width)
    gh = np.empty((2, width))
    hist, acc = np.empty((2 * kc + kr, width)), np.empty((3, width))
    sel_hist, sel_uh = np.empty((2 * kc + kr, width)), np.empty((6, width))
    k_state = 0
    for i0 in range(0, n, CHUNK):
        c = min(CHUNK, n - i0)
        wh[0], uh[:, 0] = st[1], u
        _shaft_pass(
            c,
            h,
            st,
            prescribed,
            w_fixed,
            op,
            drive,
            table,
            g,
            step0 + i0 + 1,
            noise,
            key,
            wh,
            uh,
            out_shaft[i0:],
        )
        for i in range(c + 1):
            spin[i] = i_rotor * wh[i]
        _structure_pass(
            c, kc, kr, wk, spin, uh, om_d, contact[0], contact[1], fh, gyro_d[0], gh, hist, st
        )
        _output_pass(c, fast[0], fast[1], hist, uh, acc, out_fast, i0)
        if contact[0][C_ON] != 0.0:
            _add_feedthrough(c, contact[2], fh, out_fast, i0)
        if gyro_d[0]:
            _add_gyro_feedthrough(c, gyro_d[1], gh, out_fast, i0)
        first = (dec - (step0 + i0 + 1) % dec) % dec
        count = _gather_pass(first, c, dec, hist, uh, sel_hist, sel_uh)
        _output_pass(count, states[0], states[1], sel_hist, sel_uh, acc, out_states, k_state)
        k_state += count
        u[:] = uh[:, c]


def point_rows(
    structure: Structure, r, body: str = 'housing', rotation: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """(C, D) output rows of a point ``r`` (O_ref) of ``body`` ('housing' or 'kit'): its
    acceleration (3) [m/s^2], then the body's rotation (3) [rad] unless ``rotation`` is False
    (each fast output row costs about 3 ns per step).

    D (rows x 12) is the direct term per unit generalised force on the 12 DOFs [m/s^2 per N or
    N m]: the kit load (its first 6 columns) reaches a kit point directly but not the housing,
    a kit <-> housing contact force reaches both.
    """
    a_cont, _ = state_space(structure)
    p = structure.housing_point(r) if body == 'housing' else structure.kit_point(r)
    c, d = np.zeros((6 if rotation else 3, a_cont.shape[0])), np.zeros((6 if rotation else 3, 12))
    c[:3], d[:3] = p @ a_cont[12:24, :], p @ np.linalg.inv(structure.mass)
    if rotation:
        first = 9 if body == 'housing' else 3  # rotation DOFs of the body in q
        c[3:, first : first + 3] = np.eye(3)
    return c, d


class Simulator:
    """Fixed-step simulator of one compressor; see the module docstring for the scheme.

    ``fast_outputs`` is an (n_fast x 24) matrix C on [q; q'] (or on the whole state with the
    internal variables, as :meth:`point_outputs` gives) and optional (n_fast x 12) D giving
    ``y = C x + D Q`` at every internal step, Q the generalised force on the 12 DOFs (the kit load
    u and a contact's force; e.g. a sensor's acceleration, see :meth:`point_outputs`);
    ``state_decimation`` sets how often x is recorded; ``seed`` seeds a worn bearing's noise.

    Nonlinear loads: a worn bearing's random force (``mechanism.bearing_noise_force``) is part
    of the kit load, a sample per step linearly interpolated by the first-order hold (white to
    within 2 % up to internal_rate / 20). An intermittent contact (``comp.contacts``) is
    explicit like the gyroscopic moment: its force is computed from the state at the step start
    and held over the step, equal and opposite on kit and housing. Its spring part uses the
    closure predicted half a step ahead, ``delta + (h / 2) delta'``: an undamped contact then
    keeps a restitution of 1 (within 0.1 % up to omega h = 1; the step-start closure would
    gain about (pi / 4) omega h per impact), damped ones follow exp(-pi zeta) to 1 % up to
    omega h = 0.5.
    """

    def __init__(
        self,
        comp: Compressor,
        *,
        fast_outputs: tuple[np.ndarray, np.ndarray | None] | None = None,
        state_decimation: int = 1,
        prescribed_speed: float | None = None,
        structure: Structure | None = None,
        seed: int = 0,
    ):
        if state_decimation < 1:
            raise ValueError(f'state_decimation must be >= 1, got {state_decimation}')
        self.h = 1.0 / comp.simulation.internal_rate
        self.motor_on = False
        self.prescribed_speed = prescribed_speed
        self.state_decimation = int(state_decimation)
        self.state = SimState()
        self.drive = (0.0, comp.simulation.line_frequency, 0.0, comp.simulation.line_frequency)
        self._key = noise_key(seed)
        self._configure(comp, structure or assemble(comp), fast_outputs)
        self.state.zt = np.zeros(self.modal.d.shape[0], dtype=complex)
        self.state.gas_c = self._suction_gas_constant(0.0)

    def _configure(self, comp: Compressor, structure: Structure, fast_outputs) -> None:
        self.comp, self.structure = comp, structure
        self._p = kinematics.pack(comp.mechanism)
        self._g, self._m = gas_cycle.pack(comp.gas), motor.pack(comp.motor)
        self._table = crank_tables.build(self._p, self._g)
        self.a_cont, self.b_cont = state_space(structure)
        self.modal = ModalPropagator.build(self.a_cont, self.b_cont, self.h)
        n_full = self.a_cont.shape[0]
        c, d = fast_outputs if fast_outputs is not None else (np.zeros((0, N_STATE)), None)
        c = np.asarray(c, dtype=float)
        if c.shape[1] not in (N_STATE, n_full):
            raise ValueError(
                f'fast-output C must have {N_STATE} or {n_full} columns, got {c.shape[1]}'
            )
        c = np.hstack([c, np.zeros((c.shape[0], n_full - c.shape[1]))])
        d = np.zeros((c.shape[0], 12)) if d is None else np.asarray(d, dtype=float)
        if d.shape != (c.shape[0], 12):
            raise ValueError(
                f'fast-output D must be {c.shape[0]} x 12 (generalised forces), got {d.shape}'
            )
        self.fast_outputs = (c, d)
        omega_rows = np.zeros((2, n_full))
        omega_rows[0, 15], omega_rows[1, 16] = 1.0, 1.0
        contact_rows, e_contact, self._contact = self._contact_terms(comp, structure, d)
        self._work = self.modal.work_vector(omega_rows, contact_rows, e_contact)
        self._omega_d = self.modal.output(omega_rows)[1]
        self._noise = bearing_noise_terms(comp)
        self._fast = self.modal.real_output(c, d[:, KIT])
        dg = d[:, 3:5].copy()  # the kit's rotation columns: where the gyroscopic moment enters
        self._gyro_d = (bool(np.any(dg)), dg)
        self._states = self.modal.real_output(np.eye(n_full)[:N_STATE])

    def _contact_terms(self, comp: Compressor, structure: Structure, d: np.ndarray):
        """Output rows (2 x state size) of the contact's closure predicted h / 2 ahead [m] and its
        speed [m/s], the held force's modal input, and the kernel's (contact array, cd, dc).
        """
        arr, g = np.zeros(5), np.zeros(12)
        if comp.contacts:
            ct = comp.contacts[0]
            g = np.asarray(ct.normal) @ (
                structure.kit_point(ct.position) - structure.housing_point(ct.position)
            )
            arr[:] = 1.0, ct.gap, ct.stiffness, ct.damping, float(ct.sides == 'both')
        rows, b = np.zeros((2, self.a_cont.shape[0])), np.zeros(self.a_cont.shape[0])
        rows[0, :12], rows[0, 12:24], rows[1, 12:24] = g, 0.5 * self.h * g, g
        b[12:24] = np.linalg.solve(structure.mass, g)
        cd = self.modal.output(rows)[1]
        return rows, self.modal.held_input(self.a_cont, b, self.h), (arr, cd, d @ g)

    def _suction_gas_constant(self, beta: float) -> float:
        i, dx = crank_tables.locate(beta, self._table)
        return self._g[gas_cycle.PS] * crank_tables.value(self._table, i, dx, crank_tables.V_POS_N)

    def point_outputs(
        self, r, body: str = 'housing', rotation: bool = True
    ) -> tuple[np.ndarray, np.ndarray]:
        """(C, D) rows for a point of the housing or the kit, see :func:`point_rows`."""
        return point_rows(self.structure, r, body, rotation)

    @property
    def pressures(self) -> tuple[float, float]:
        """(suction, discharge) pressure [Pa] in force."""
        return float(self._g[gas_cycle.PS]), float(self._g[gas_cycle.PD])

    def set_pressures(self, suction: float, discharge: float) -> None:
        """Suction and discharge pressure [Pa] seen by the valves from the next step on."""
        self._g[gas_cycle.PS], self._g[gas_cycle.PD] = suction, discharge

    @property
    def x(self) -> np.ndarray:
        """Physical structural state [q; q'] (24) [m, rad, m/s, rad/s]."""
        return self.modal.to_physical(self.state.zt, self.state.u)[:N_STATE]

    @property
    def time(self) -> float:
        """Simulated time of the current state [s]."""
        return self.state.step * self.h

    def set_compressor(
        self,
        comp: Compressor,
        structure: Structure | None = None,
        fast_outputs: tuple[np.ndarray, np.ndarray | None] | None = None,
    ) -> None:
        """Swap parameters (a scenario's parameter change); the physical state carries over.

        ``fast_outputs`` replaces the output rows (they usually depend on the structure).
        """
        if comp.simulation.internal_rate != self.comp.simulation.internal_rate:
            raise ValueError('the internal rate cannot change during a run')
        x = self.modal.to_physical(self.state.zt, self.state.u)  # with the internal variables
        self._configure(comp, structure or assemble(comp), fast_outputs or self.fast_outputs)
        self.state.zt = self.modal.to_modal(x, self.state.u)

    SNAPSHOT_FIELDS = (
        'state',
        'drive',
        'motor_on',
        '_g',
    )  # what evolves: state, inputs, pressures

    def snapshot(self) -> dict:
        """The state and inputs at the current step (:mod:`.snapshot`)."""
        return snapshot.capture(self, self.SNAPSHOT_FIELDS)

    def restore(self, saved: dict) -> None:
        """Back to a :meth:`snapshot` (same parameters): the next steps recompute bit for bit."""
        snapshot.restore(self, saved)

    @property
    def line_frequency(self) -> float:
        """Drive (line) frequency [Hz] at the current step: a value, or where a ramp has got to."""
        anchor, start, slope_, end = self.drive
        return float(line.ramp_value(start, slope_, end, float(self.state.step) - anchor))

    @line_frequency.setter
    def line_frequency(self, hz: float) -> None:
        """A constant drive frequency [Hz] from the next step on (ends a ramp)."""
        self.drive = (float(self.state.step), float(hz), 0.0, float(hz))

    def ramp_line(self, to_hz: float, duration: float) -> None:
        """A linear drive-frequency ramp from the current frequency to ``to_hz`` [Hz] over
        ``duration`` [s], then held there (0 s: a step): a per-step input of the kernel, not a
        block restart. ``drive`` = (start step, start [Hz], slope [Hz per step], end [Hz]).
        """
        if not (math.isfinite(duration) and duration >= 0.0):
            raise ValueError(f'ramp duration must be finite and >= 0 s, got {duration}')
        start, to_hz = self.line_frequency, float(to_hz)
        if duration == 0.0 or to_hz == start:
            self.line_frequency = to_hz
            return
        self.drive = (float(self.state.step), start, (to_hz - start) * self.h / duration, to_hz)

    def step(self, n: int) -> Block:
        """Advance ``n`` whole steps; inputs set before the call apply from its first step."""
        if n < 0:
            raise ValueError(f'step count must be >= 0, got {n}')
        if not (math.isfinite(self.line_frequency) and self.line_frequency > 0.0):
            raise ValueError(
                f'line frequency must be finite and > 0 Hz, got {self.line_frequency}'
            )
        s, dec, prescribed = self.state, self.state_decimation, self.prescribed_speed is not None
        op = line_point(float(self.line_frequency), bool(self.motor_on), self._m, self._p)
        if not prescribed:  # inputs may have changed since the last step: restart the slope
            s.alpha = slope(s.beta, s.w, s.gas_c, self._table, op, self._g)
            load_at(
                s.step,
                s.beta,
                s.w,
                s.alpha,
                self._table,
                self._noise,
                self._key,
                s.u.reshape(6, 1),
                0,
            )
        first = s.step + 1
        out_shaft, out_fast = np.empty((n, 4)), np.empty((n, self._fast[0].shape[0]))
        out_states = np.empty(((s.step + n) // dec - s.step // dec, N_STATE))
        st = np.array([s.beta, s.w, s.alpha, s.gas_c, s.gyro[0], s.gyro[1]])
        wk, (kc, kr) = self._work, self.modal.padded_modes()
        self.modal.pack(s.zt, wk)
        drive = np.array([*self.drive, self._m[motor.POLES]])
        _advance(
            n,
            self.h,
            st,
            kc,
            kr,
            wk,
            s.u,
            op,
            drive,
            prescribed,
            float(self.prescribed_speed or 0.0),
            float(self._p[kinematics.I_ROT]),
            self._table,
            self._g,
            self._noise,
            self._key,
            self._omega_d,
            self._contact,
            self._gyro_d,
            self._fast,
            self._states,
            dec,
            s.step,
            out_shaft,
            out_fast,
            out_states,
        )
        s.beta, s.w, s.alpha, s.gas_c = st[:4].tolist()
        s.gyro = st[4:6].copy()
        s.zt = self.modal.unpack(wk)
        s.step += n
        st_idx = np.arange((first - 1) // dec + 1, s.step // dec + 1) * dec
        return Block(np.arange(first, first + n), out_shaft, out_fast, st_idx, out_states)
