"""Fixed-step time-domain simulation of shaft + kit + housing (paper section 4.2).

Explicit state (Drake-style): ``SimState`` holds the step counter, the shaft's (beta, w, alpha),
the 24-element structural state ``x = [q; q']`` and the current kit load ``u``. Inputs (motor
on/off, line frequency) are plain attributes of :class:`Simulator` and take effect at the next
step. :meth:`Simulator.step` advances any number of whole steps and returns a :class:`Block`;
stepping in blocks of any size gives bit-identical results to one long run.

Per step of ``h = 1 / internal_rate``:

1. the shaft (eq. 10) advances by classical RK4, as in the paper; the kit's small motion does
   not feed back into it (linear-vibration assumption);
2. the kit load ``u = A(beta) w^2 + B(beta) alpha`` is evaluated at the new step;
3. the linear 12-DOF structure (eq. 8) advances *exactly* for a load that is linear over the
   step (first-order hold): ``x+ = Phi x + Ga u_n + Gb u_n+1`` with ``Phi = expm(A_c h)``;
   the gyroscopic moment ``-Omega x I_R w z`` is added to the load, held over the step from the
   state at its start.

Optionally the shaft speed is prescribed (``prescribed_speed``): beta = w t, alpha = 0 -- the
paper's eq. 9 assumption, for comparison with ``harmonic_response(constant_speed=True)``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from ._jit import kernel
from scipy.linalg import eig, expm

from . import crank_tables, gas_cycle, kinematics, motor
from . import crank_tables as tab
from .motor import motor_torque
from .params import Compressor
from .shaft import rk4_step, table_acceleration, update_trapped_gas
from .suspension import KIT, Structure, assemble

N_STATE = 24
SHAFT_FIELDS = ('beta', 'w', 'alpha', 'motor_torque')


def state_space(structure: Structure) -> tuple[np.ndarray, np.ndarray]:
    """Continuous first-order matrices: x' = A x + B u, x = [q; q'] (24), u = kit load (6)."""
    n = structure.mass.shape[0]
    minv = np.linalg.inv(structure.mass)
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:, :n] = -minv @ structure.stiffness
    a[n:, n:] = -minv @ structure.damping
    b = np.zeros((2 * n, 6))
    b[n:, :] = minv[:, KIT]
    return a, b


def foh_discretise(a: np.ndarray, b: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact discretisation for an input linear over each step (first-order hold).

    Returns (Phi, Ga, Gb) with ``x+ = Phi x + Ga u_n + Gb u_n+1``, from the matrix exponential of
    the augmented system ``[[A h, B h, 0], [0, 0, I], [0, 0, 0]]``.
    """
    n, m = b.shape
    big = np.zeros((n + 2 * m, n + 2 * m))
    big[:n, :n], big[:n, n:n + m], big[n:n + m, n + m:] = a * h, b * h, np.eye(m)
    e = expm(big)
    phi, g0, g1 = e[:n, :n], e[:n, n:n + m], e[:n, n + m:]
    return phi, g0 - g1, g1


@dataclass(frozen=True)
class ModalPropagator:
    """The FOH recurrence in complex modal coordinates of A_c (one mode per conjugate pair).

    With ``x = sum_j w_j Re(v_j z_j)`` (w_j = 2 for a pair, 1 for a real mode) the recurrence is
    diagonal. The kernel carries ``zt = z - Gb_m u`` so that each step needs one input product:
    ``zt+ = d zt + E u_n + Eg g_n`` with ``d = exp(lambda h)``, ``E = d Gb_m + Ga_m`` and the
    gyroscopic moment g (Mx, My) held over the step. Any linear output ``C x + D u`` becomes
    ``Re(Cm zt) + Dm u`` (see :meth:`output`).
    """

    d: np.ndarray
    e: np.ndarray
    e_gyro: np.ndarray
    vw: np.ndarray
    vinv: np.ndarray
    gb: np.ndarray

    @classmethod
    def build(cls, a: np.ndarray, b: np.ndarray, h: float) -> 'ModalPropagator':
        phi, ga, gb = foh_discretise(a, b, h)
        lam, v = eig(a)
        keep = np.flatnonzero(lam.imag >= -1e-9 * np.abs(lam).max())
        keep = keep[np.argsort(np.abs(lam[keep]))]
        weight = np.where(np.abs(lam[keep].imag) > 1e-9 * np.abs(lam).max(), 2.0, 1.0)
        if weight.sum() != a.shape[0]:
            raise ValueError('state matrix eigenvalues do not pair up; cannot build modal form')
        vinv = np.linalg.inv(v)
        d_all = np.exp(lam * h)
        rebuilt = (v * d_all) @ vinv
        if np.abs(rebuilt - phi).max() > 1e-8 * np.abs(phi).max():
            raise ValueError('structure has (nearly) defective modes: modal propagation is inaccurate')
        ga_m, gb_m = vinv[keep] @ ga, vinv[keep] @ gb
        d = d_all[keep]
        return cls(d, d[:, None] * gb_m + ga_m, (ga_m + gb_m)[:, 3:5], v[:, keep] * weight,
                   vinv[keep], gb_m)

    def output(self, c: np.ndarray, dmat: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(Cm, Dm) so that ``C x + D u = Re(Cm zt) + Dm u``."""
        cm = c @ self.vw
        dm = (cm @ self.gb).real + (0.0 if dmat is None else dmat)
        return np.ascontiguousarray(cm), np.ascontiguousarray(dm)

    def to_modal(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """zt from the physical state x and current load u."""
        return self.vinv @ x - self.gb @ u

    def to_physical(self, zt: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Physical state x (24) from zt and u."""
        cm, dm = self.output(np.eye(self.vw.shape[0]))
        return (cm @ zt).real + dm @ u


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

    def copy(self) -> 'SimState':
        return SimState(self.step, self.beta, self.w, self.alpha, self.gas_c, self.zt.copy(),
                        self.u.copy())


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
        return Block(*(np.concatenate([getattr(b, f) for b in blocks]) for f in
                       ('index', 'shaft', 'fast', 'state_index', 'states')))


@kernel
def kit_load(beta, w, alpha, table, out):
    """Kit load u = A(beta) w^2 + B(beta) alpha (6,) [N, N m] from the crank tables."""
    i, dx = tab.locate(beta, table)
    for j in range(6):
        out[j] = (tab.value(table, i, dx, tab.LOAD_A + j) * w * w
                  + tab.value(table, i, dx, tab.LOAD_B + j) * alpha)


@kernel
def _re_dot(mr, mi, row, zr, zi, d, u):
    """Re(M[row] . z) + D[row] . u for split real/imaginary arrays."""
    acc = 0.0
    for j in range(zr.shape[0]):
        acc += mr[row, j] * zr[j] - mi[row, j] * zi[j]
    for j in range(6):
        acc += d[row, j] * u[j]
    return acc


@kernel
def _advance(n, h, st, zr, zi, u, line_hz, on, prescribed, w_fixed, p, table, g, m, dr, di,
             er, ei, egr, egi, omr, omi, omd, cfr, cfi, cfd, vwr, vwi, vwd, dec, step0,
             out_shaft, out_fast, out_states):
    """Compiled loop: n steps in place on st = [beta, w, alpha, gas_c], modal zt = zr + i zi, u."""
    nk, nf = zr.shape[0], cfr.shape[0]
    k_state = 0
    for i in range(n):
        beta, w = st[0], st[1]
        gyro_x = -p[kinematics.I_ROT] * w * _re_dot(omr, omi, 1, zr, zi, omd, u)
        gyro_y = p[kinematics.I_ROT] * w * _re_dot(omr, omi, 0, zr, zi, omd, u)
        for k in range(nk):
            re = dr[k] * zr[k] - di[k] * zi[k] + egr[k, 0] * gyro_x + egr[k, 1] * gyro_y
            im = dr[k] * zi[k] + di[k] * zr[k] + egi[k, 0] * gyro_x + egi[k, 1] * gyro_y
            for j in range(6):
                re += er[k, j] * u[j]
                im += ei[k, j] * u[j]
            zr[k], zi[k] = re, im
        if prescribed:
            beta1, w1, al1 = beta + w_fixed * h, w_fixed, 0.0
        else:
            beta1, w1 = rk4_step(beta, w, st[2], st[3], h, line_hz, on, table, p, g, m)
            st[3] = update_trapped_gas(st[3], beta, beta1, table, g)
            al1 = table_acceleration(beta1, w1, st[3], line_hz, on, table, p, g, m)
        kit_load(beta1, w1, al1, table, u)
        st[0], st[1], st[2] = beta1, w1, al1
        out_shaft[i, 0], out_shaft[i, 1], out_shaft[i, 2] = beta1, w1, al1
        out_shaft[i, 3] = 0.0 if prescribed else motor_torque(w1, line_hz, on, m)
        for r in range(nf):
            out_fast[i, r] = _re_dot(cfr, cfi, r, zr, zi, cfd, u)
        if (step0 + i + 1) % dec == 0:
            for r in range(vwr.shape[0]):
                out_states[k_state, r] = _re_dot(vwr, vwi, r, zr, zi, vwd, u)
            k_state += 1


def housing_point_rows(structure: Structure, r) -> tuple[np.ndarray, np.ndarray]:
    """(C, D) output rows of a housing point: acceleration (3) [m/s^2], housing rotation (3) [rad].

    The housing carries no direct load, so its acceleration is a function of the state alone.
    """
    a_cont, _ = state_space(structure)
    c = np.zeros((6, N_STATE))
    c[:3] = structure.housing_point(r) @ a_cont[12:, :]
    c[3:, 9:12] = np.eye(3)
    return c, np.zeros((6, 6))


class Simulator:
    """Fixed-step simulator of one compressor; see the module docstring for the scheme.

    ``fast_outputs`` is an (n_fast x 24) matrix C and optional (n_fast x 6) D giving
    ``y = C x + D u`` at every internal step (e.g. a sensor's acceleration, see
    :meth:`housing_point_outputs`); ``state_decimation`` sets how often x is recorded.
    """

    def __init__(self, comp: Compressor, *, fast_outputs: tuple[np.ndarray, np.ndarray | None] | None = None,
                 state_decimation: int = 1, prescribed_speed: float | None = None,
                 structure: Structure | None = None):
        if state_decimation < 1:
            raise ValueError(f'state_decimation must be >= 1, got {state_decimation}')
        self.h = 1.0 / comp.simulation.internal_rate
        self.line_frequency = comp.simulation.line_frequency
        self.motor_on = False
        self.prescribed_speed = prescribed_speed
        self.state_decimation = int(state_decimation)
        self.state = SimState()
        self._configure(comp, structure or assemble(comp), fast_outputs)
        self.state.gas_c = self._suction_gas_constant(0.0)

    def _configure(self, comp: Compressor, structure: Structure, fast_outputs) -> None:
        self.comp, self.structure = comp, structure
        self._p = kinematics.pack(comp.mechanism)
        self._g, self._m = gas_cycle.pack(comp.gas), motor.pack(comp.motor)
        self._table = crank_tables.build(self._p, self._g)
        self.a_cont, self.b_cont = state_space(structure)
        self.modal = ModalPropagator.build(self.a_cont, self.b_cont, self.h)
        c, d = fast_outputs if fast_outputs is not None else (np.zeros((0, N_STATE)), None)
        self.fast_outputs = (np.asarray(c, dtype=float), d)
        self._fast = self.modal.output(self.fast_outputs[0], d)
        omega_rows = np.zeros((2, N_STATE))
        omega_rows[0, 15], omega_rows[1, 16] = 1.0, 1.0
        self._omega = self.modal.output(omega_rows)
        self._states = self.modal.output(np.eye(N_STATE))

    def _suction_gas_constant(self, beta: float) -> float:
        i, dx = crank_tables.locate(beta, self._table)
        return self._g[gas_cycle.PS] * crank_tables.value(self._table, i, dx, crank_tables.V_POS_N)

    def housing_point_outputs(self, r) -> tuple[np.ndarray, np.ndarray]:
        """(C, D) rows for a housing point: acceleration (3) [m/s^2] then housing rotation (3) [rad]."""
        return housing_point_rows(self.structure, r)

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
        return self.modal.to_physical(self.state.zt, self.state.u)

    @property
    def time(self) -> float:
        """Simulated time of the current state [s]."""
        return self.state.step * self.h

    def set_compressor(self, comp: Compressor, structure: Structure | None = None,
                       fast_outputs: tuple[np.ndarray, np.ndarray | None] | None = None) -> None:
        """Swap parameters (a scenario's parameter change); the physical state carries over.

        ``fast_outputs`` replaces the output rows (they usually depend on the structure).
        """
        if comp.simulation.internal_rate != self.comp.simulation.internal_rate:
            raise ValueError('the internal rate cannot change during a run')
        x = self.x
        self._configure(comp, structure or assemble(comp), fast_outputs or self.fast_outputs)
        self.state.zt = self.modal.to_modal(x, self.state.u)

    def step(self, n: int) -> Block:
        """Advance ``n`` whole steps; inputs set before the call apply from its first step."""
        if n < 0:
            raise ValueError(f'step count must be >= 0, got {n}')
        if not (math.isfinite(self.line_frequency) and self.line_frequency > 0.0):
            raise ValueError(f'line frequency must be finite and > 0 Hz, got {self.line_frequency}')
        s, dec, prescribed = self.state, self.state_decimation, self.prescribed_speed is not None
        if not prescribed:  # inputs may have changed since the last step: restart the slope
            s.alpha = table_acceleration(s.beta, s.w, s.gas_c, float(self.line_frequency),
                                         bool(self.motor_on), self._table, self._p, self._g, self._m)
            kit_load(s.beta, s.w, s.alpha, self._table, s.u)
        first = s.step + 1
        out_shaft, out_fast = np.empty((n, 4)), np.empty((n, self._fast[0].shape[0]))
        out_states = np.empty(((s.step + n) // dec - s.step // dec, N_STATE))
        st = np.array([s.beta, s.w, s.alpha, s.gas_c])
        zr, zi = s.zt.real.copy(), s.zt.imag.copy()
        (cfm, cfd), (omm, omd), (vwm, vwd), mo = self._fast, self._omega, self._states, self.modal
        _advance(n, self.h, st, zr, zi, s.u, float(self.line_frequency), bool(self.motor_on), prescribed,
                 float(self.prescribed_speed or 0.0), self._p, self._table, self._g,
                 self._m, mo.d.real.copy(), mo.d.imag.copy(), mo.e.real.copy(), mo.e.imag.copy(),
                 mo.e_gyro.real.copy(), mo.e_gyro.imag.copy(), omm.real.copy(), omm.imag.copy(), omd,
                 cfm.real.copy(), cfm.imag.copy(), cfd, vwm.real.copy(), vwm.imag.copy(), vwd, dec,
                 s.step, out_shaft, out_fast, out_states)
        s.beta, s.w, s.alpha, s.gas_c = (float(v) for v in st)
        s.zt = zr + 1j * zi
        s.step += n
        st_idx = np.arange((first - 1) // dec + 1, s.step // dec + 1) * dec
        return Block(np.arange(first, first + n), out_shaft, out_fast, st_idx, out_states)
