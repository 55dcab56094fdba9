"""Speed of the model: the time-domain kernel against generic integrators, frequency domain, modes.

Not a test: prints a markdown report (best of ``--repeat`` after a warm-up; numba compilation is
excluded and reported separately):

(a) ``Simulator``, the paper's scenario (section 5.2): motor on at t = 0 from rest, off at
    t = 10 s, 18 s at the internal rate (20 kHz), one housing-point accelerometer's fast
    outputs and the state recorded every 10 steps. Also with the 3 acceleration rows only and
    in 10 ms blocks (the per-call overhead a node stepping at 100 Hz pays).
(b) ``scipy.integrate.solve_ivp`` (RK45, rtol 1e-8) on the same ODE written out in 2 + n states
    (beta, w, q, q', the hysteretic links' internal variables; n = 72): closed-form shaft equation
    with the ideal cycle P(beta), closed-form kit loads, dense A_c, the gyroscopic moment from
    the state; right-hand side compiled with numba.
    Only the first ``--ivp-seconds`` are integrated and the time is extrapolated per simulated
    second (the start-up is the most demanding part, so this is if anything pessimistic for
    the later steady running and optimistic for nothing).
(c) classical RK4 at the internal step over the same (2 + n)-state ODE in plain Python/numpy (the
    paper's method; the closed forms are the model's compiled scalar functions, called per
    stage): the first 0.5 s, extrapolated.
(d) the same RK4 loop compiled with numba, full 18 s.
(e) ``harmonic_response(comp, orders=20)`` and ``natural_modes`` of the coupled and rigid-base
    structures.

``--baseline REV`` also times the ``Simulator`` of git revision REV (extracted to a temporary
directory under another package name) in the same run, side by side, in one block and in 10 ms
blocks (the per-call overhead). Usage::

    PYTHONPATH=. python benchmarks/bench_model.py --baseline 1536769 > benchmarks/RESULTS_model.md
"""

from __future__ import annotations

import argparse
import datetime
import importlib
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np
import scipy
from numba import njit
from scipy.integrate import solve_ivp

from compressor_vib_ros.model import (
    gas_cycle,
    harmonic,
    integrator,
    kinematics,
    modal,
    motor,
    params,
)
from compressor_vib_ros.model.kinematics import I_ROT, load_coefficients
from compressor_vib_ros.model.shaft import angular_acceleration
from compressor_vib_ros.model.suspension import assemble, rigid_base

REPO = Path(__file__).resolve().parents[1]
T_TOTAL, T_OFF, DECIMATION = 18.0, 10.0, 10


def timed(fn) -> tuple[float, float, object]:
    """(CPU time of this thread [s], wall time [s], result) of one call.

    The machine is shared: wall time includes the time the thread waits for a core, CPU time
    does not (on an idle core the two agree), so CPU time is the figure of merit here.
    """
    c0, w0 = time.thread_time(), time.perf_counter()
    result = fn()
    return time.thread_time() - c0, time.perf_counter() - w0, result


def best_of(fn, repeat: int) -> tuple[float, float, object]:
    """(minimum CPU time [s], minimum wall time [s], last result) of ``repeat`` calls after a
    warm-up call.
    """
    result, cpu, wall = fn(), math.inf, math.inf
    for _ in range(repeat):
        c, w, result = timed(fn)
        cpu, wall = min(cpu, c), min(wall, w)
    return cpu, wall, result


# ---------------------------------------------------------------- (a) the Simulator, scenario


def paper_scenario(module, comp, rows: int = 6, block_s: float | None = None):
    """A fresh ``module.Simulator`` and a function running the 18 s scenario on it (motor off at
    10 s; returns the recorded states): construction stays out of the timed call.
    """
    probe = module.Simulator(comp)
    rows_of = (
        getattr(probe, 'point_outputs', None) or probe.housing_point_outputs
    )  # its name before 2026-12-15
    c, d = rows_of(comp.sensors[0].position)
    sim = module.Simulator(comp, fast_outputs=(c[:rows], d[:rows]), state_decimation=DECIMATION)
    rate = comp.simulation.internal_rate
    n_total, n_off = int(round(T_TOTAL * rate)), int(round(T_OFF * rate))
    block = n_total if block_s is None else int(round(block_s * rate))

    def run():
        sim.motor_on, states = True, []
        while sim.state.step < n_total:
            if sim.state.step == n_off:
                sim.motor_on = False
            limit = n_off if sim.state.step < n_off else n_total
            states.append(sim.step(min(block, limit - sim.state.step)).states)
        return np.concatenate(states)

    return run


def ideal_start_states(module, comp, seconds: float):
    """States every DECIMATION steps over ``seconds`` from rest, the cylinder at P_D at TDC.

    The Simulator's trapped gas starts at suction pressure; the closed-form ODE's ideal cycle
    starts the expansion from P_D V_c^n. Starting the trapped gas there too makes the two models
    identical in forward rotation, so their difference measures the integration alone.
    """
    sim = module.Simulator(comp, state_decimation=DECIMATION)
    sim.state.gas_c *= comp.gas.discharge_pressure / comp.gas.suction_pressure
    sim.motor_on = True
    return sim.step(int(round(seconds * comp.simulation.internal_rate))).states


def load_revision(rev: str, tmp: Path):
    """The ``integrator`` and ``params`` modules of git revision ``rev``, as package cvr_<rev>
    (its ``config/`` is extracted beside it, so the baseline runs with its own compressor.yaml).
    """
    name = f'cvr_{rev}'
    archive = subprocess.run(
        ['git', '-C', str(REPO), 'archive', rev, 'compressor_vib_ros', 'config'],
        check=True,
        capture_output=True,
    ).stdout
    subprocess.run(['tar', '-x', '-C', str(tmp)], input=archive, check=True)
    (tmp / 'compressor_vib_ros').rename(tmp / name)
    sys.path.insert(0, str(tmp))
    return (
        importlib.import_module(f'{name}.model.integrator'),
        importlib.import_module(f'{name}.model.params'),
    )


def cold_compile_seconds() -> float:
    """Wall time of the first Simulator + step in a fresh process with an empty numba cache."""
    code = (
        'import time; from compressor_vib_ros.model import integrator, params; '
        'comp = params.load_compressor(); t0 = time.perf_counter(); '
        'sim = integrator.Simulator(comp); sim.motor_on = True; sim.step(10); '
        'print(time.perf_counter() - t0)'
    )
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, PYTHONPATH=str(REPO))
        out = subprocess.run(
            [sys.executable, '-c', code], env=env, check=True, capture_output=True, text=True
        ).stdout
    return float(out.split()[-1])


# -------------------------------------------- the (2 + n)-state ODE for (b), (c), (d)


class Ode:
    """x' for y = [beta, w, q (12), q' (12), internal variables]: eq. 10 (closed forms) and
    eq. 8 with the kit load and the hysteretic links' internal variables (n structural states).
    """

    def __init__(self, comp):
        self.p, self.g = kinematics.pack(comp.mechanism), gas_cycle.pack(comp.gas)
        self.m = motor.pack(comp.motor)
        self.a_c, self.b_c = integrator.state_space(assemble(comp))
        self.i_rot, self.line_hz = float(self.p[I_ROT]), float(comp.simulation.line_frequency)
        self.rate = comp.simulation.internal_rate
        self.size = 2 + self.a_c.shape[0]
        self.scale = np.r_[
            1.0, 1.0, np.full(12, 1e-5), np.full(12, 1e-3), np.full(self.size - 26, 1e-5)
        ]


@njit(cache=True, error_model='numpy')
def _rhs(y, on, p, g, m, a_c, b_c, i_rot, line_hz, work, dy):
    """The (2 + n)-state right-hand side into ``dy``; the motor is on when ``on``; work
    (3, 6) scratch.
    """
    beta, w = y[0], y[1]
    alpha = angular_acceleration(beta, w, line_hz, on, p, g, m)
    a, b, u = work[0], work[1], work[2]
    load_coefficients(beta, p, a, b)
    for j in range(6):
        u[j] = a[j] * (w * w) + b[j] * alpha
    u[3] -= i_rot * w * y[2 + 16]  # gyroscopic moment -Omega x I_R w z, Omega = (q'_rx, q'_ry)
    u[4] += i_rot * w * y[2 + 15]
    dy[0], dy[1] = w, alpha
    for r in range(a_c.shape[0]):
        acc = 0.0
        for k in range(a_c.shape[0]):
            acc += a_c[r, k] * y[2 + k]
        for j in range(6):
            acc += b_c[r, j] * u[j]
        dy[2 + r] = acc


def ivp_run(ode: Ode, seconds: float, n_eval: int):
    """solve_ivp RK45 over [0, seconds] (motor on), the state at n_eval equally spaced times."""
    args = (True, ode.p, ode.g, ode.m, ode.a_c, ode.b_c, ode.i_rot, ode.line_hz, np.empty((3, 6)))

    def fun(_t, y):
        dy = np.empty(ode.size)
        _rhs(y, *args, dy)
        return dy

    t_eval = np.arange(1, n_eval + 1) * (seconds / n_eval)
    sol = solve_ivp(
        fun,
        (0.0, seconds),
        np.zeros(ode.size),
        method='RK45',
        rtol=1e-8,
        atol=1e-8 * ode.scale * 1e-4,
        t_eval=t_eval,
    )
    return sol.y.T, sol.nfev


def rk4_numpy(ode: Ode, seconds: float):
    """Classical RK4 at the internal step in a Python loop; states every DECIMATION steps."""
    h, n = 1.0 / ode.rate, int(round(seconds * ode.rate))
    p, g, m, a_c, b_c, i_rot, line = ode.p, ode.g, ode.m, ode.a_c, ode.b_c, ode.i_rot, ode.line_hz
    a, b = np.empty(6), np.empty(6)

    def f(y):
        beta, w = y[0], y[1]
        alpha = angular_acceleration(beta, w, line, True, p, g, m)
        load_coefficients(beta, p, a, b)
        u = a * (w * w) + b * alpha
        u[3] -= i_rot * w * y[18]
        u[4] += i_rot * w * y[17]
        return np.concatenate(([w, alpha], a_c @ y[2:] + b_c @ u))

    y, out = np.zeros(ode.size), []
    for k in range(n):
        k1 = f(y)
        k2 = f(y + 0.5 * h * k1)
        k3 = f(y + 0.5 * h * k2)
        k4 = f(y + h * k3)
        y = y + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        if (k + 1) % DECIMATION == 0:
            out.append(y)
    return np.array(out)


@njit(cache=True, error_model='numpy')
def _rk4_loop(n, n_on, h, p, g, m, a_c, b_c, i_rot, line_hz, dec, out):
    """Classical RK4 over n steps of h from rest, motor on for the first n_on; no
    allocation inside.
    """
    size = 2 + a_c.shape[0]
    y, y2, k = np.zeros(size), np.empty(size), np.empty((4, size))
    work = np.empty((3, 6))
    for step in range(n):
        on = step < n_on
        _rhs(y, on, p, g, m, a_c, b_c, i_rot, line_hz, work, k[0])
        for i in range(size):
            y2[i] = y[i] + 0.5 * h * k[0, i]
        _rhs(y2, on, p, g, m, a_c, b_c, i_rot, line_hz, work, k[1])
        for i in range(size):
            y2[i] = y[i] + 0.5 * h * k[1, i]
        _rhs(y2, on, p, g, m, a_c, b_c, i_rot, line_hz, work, k[2])
        for i in range(size):
            y2[i] = y[i] + h * k[2, i]
        _rhs(y2, on, p, g, m, a_c, b_c, i_rot, line_hz, work, k[3])
        for i in range(size):
            y[i] += h / 6.0 * (k[0, i] + 2.0 * k[1, i] + 2.0 * k[2, i] + k[3, i])
        if (step + 1) % dec == 0:
            out[(step + 1) // dec - 1] = y


def rk4_numba(ode: Ode, seconds: float, t_off: float = T_OFF):
    n, n_on = int(round(seconds * ode.rate)), int(round(t_off * ode.rate))
    out = np.empty((n // DECIMATION, ode.size))
    _rk4_loop(
        n,
        n_on,
        1.0 / ode.rate,
        ode.p,
        ode.g,
        ode.m,
        ode.a_c,
        ode.b_c,
        ode.i_rot,
        ode.line_hz,
        DECIMATION,
        out,
    )
    return out


def deviation(x: np.ndarray, ref: np.ndarray) -> float:
    """Max over the 24 structural states of max |x - ref| / max |ref|."""
    return float((np.abs(x - ref).max(axis=0) / np.abs(ref).max(axis=0)).max())


# ------------------------------------------------------------------------------ the report


def machine() -> str:
    try:
        model = next(
            line.split(':', 1)[1].strip()
            for line in subprocess.run(
                ['lscpu'], capture_output=True, text=True
            ).stdout.splitlines()
            if line.startswith('Model name')
        )
    except (OSError, StopIteration):
        model = platform.processor() or 'unknown CPU'
    return (
        f'{model}, nproc {os.cpu_count()}, Python {platform.python_version()}, numpy '
        f'{np.__version__}, scipy {scipy.__version__}, numba {numba.__version__}'
    )


def time_simulators(comp, repeat: int, baseline: str | None, ref: np.ndarray, t_ref: float):
    """{label: (CPU, wall time of the 18 s scenario [s], deviation vs ref or None)}, best of
    ``repeat`` interleaved rounds.
    """
    variants = {
        'Simulator (this version), 6 fast rows': (integrator, comp, {}),
        'Simulator, 3 fast rows (acceleration only)': (integrator, comp, {'rows': 3}),
        'Simulator, 6 fast rows, 10 ms blocks (1800 step() calls)': (
            integrator,
            comp,
            {'block_s': 0.01},
        ),
    }
    with tempfile.TemporaryDirectory() as tmp:
        if baseline:
            old, old_params = load_revision(baseline, Path(tmp))
            old_comp = old_params.load_compressor(
                Path(tmp) / 'config' / 'compressor.yaml'
            )  # its own file
            variants[f'Simulator ({baseline}), 6 fast rows'] = (old, old_comp, {})
            variants[f'Simulator ({baseline}), 6 fast rows, 10 ms blocks'] = (
                old,
                old_comp,
                {'block_s': 0.01},
            )
        devs = {
            label: deviation(ideal_start_states(module, c, t_ref), ref)
            for label, (module, c, kw) in variants.items()
            if not kw
        }
        cpu, wall = (
            {label: math.inf for label in variants},
            {label: math.inf for label in variants},
        )
        for module, c, kw in variants.values():  # warm-up (compiles the baseline)
            paper_scenario(module, c, **kw)()
        for _ in range(repeat):  # interleaved rounds: the machine's load hits all alike
            for label, (module, c, kw) in variants.items():
                t_cpu, t_wall, _ = timed(paper_scenario(module, c, **kw))
                cpu[label], wall[label] = min(cpu[label], t_cpu), min(wall[label], t_wall)
    return {label: (cpu[label], wall[label], devs.get(label)) for label in variants}


def time_baselines(
    ode: Ode,
    repeat: int,
    numpy_seconds: float,
    ref: np.ndarray,
    t_ivp: float,
    nfev: int,
    t_ref: float,
):
    """{label: (CPU, wall time for 18 s [s], how, deviation text)} of (b), (c), (d); ``t_ivp``
    is (CPU, wall) of the solve_ivp run over ``t_ref``.
    """
    scale = T_TOTAL / t_ref
    out = {
        f'solve_ivp RK45 rtol 1e-8 ({nfev} RHS calls)': (
            t_ivp[0] * scale,
            t_ivp[1] * scale,
            f'first {t_ref:g} s x {scale:g}',
            'reference',
        )
    }
    c_np, w_np, np_states = best_of(lambda: rk4_numpy(ode, numpy_seconds), 1)
    scale = T_TOTAL / numpy_seconds
    out['RK4 20 kHz, Python loop + numpy'] = (
        c_np * scale,
        w_np * scale,
        f'first {numpy_seconds:g} s x {scale:g}',
        f'{deviation(np_states[:, 2:26], ref[: len(np_states)]):.1e} (first {numpy_seconds:g} s)',
    )
    c_nb, w_nb, nb_states = best_of(lambda: rk4_numba(ode, T_TOTAL), repeat)
    out['RK4 20 kHz, numba loop'] = (
        c_nb,
        w_nb,
        f'best of {repeat}, full 18 s',
        f'{deviation(nb_states[: len(ref), 2:26], ref):.1e}',
    )
    return out


def time_frequency_domain(comp) -> dict[str, float]:
    """{call: best CPU time of 20 [s]}: harmonic response and natural modes."""
    structure = assemble(comp)

    def modes():
        s = assemble(comp)
        return modal.natural_modes(s), modal.natural_modes(rigid_base(s))

    return {
        'harmonic_response(comp, orders=20), full model (periodic orbit by shooting)': best_of(
            lambda: harmonic.harmonic_response(comp, orders=20), 20
        )[0],
        'harmonic_response(..., constant_speed=True, speed_hz=58.5, structure=...)': best_of(
            lambda: harmonic.harmonic_response(
                comp, orders=20, constant_speed=True, speed_hz=58.5, structure=structure
            ),
            20,
        )[0],
        'natural_modes(assemble(comp)) + natural_modes(rigid_base(...)), incl. assemble': best_of(
            modes, 20
        )[0],
    }


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--repeat', type=int, default=7)
    ap.add_argument('--baseline', help='git revision whose Simulator is timed side by side')
    ap.add_argument('--ivp-seconds', type=float, default=1.0, help='span integrated by solve_ivp')
    ap.add_argument('--numpy-seconds', type=float, default=0.5, help='span of the numpy RK4')
    args = ap.parse_args(argv)
    comp = params.load_compressor()
    rate = comp.simulation.internal_rate
    n_total = int(round(T_TOTAL * rate))
    ode = Ode(comp)
    t_ref = min(args.ivp_seconds, T_OFF)
    c_ivp, w_ivp, (ref, nfev) = best_of(
        lambda: ivp_run(ode, t_ref, int(round(t_ref * rate)) // DECIMATION),
        max(1, args.repeat // 3),
    )
    sims = time_simulators(comp, args.repeat, args.baseline, ref[:, 2:26], t_ref)
    rows = {
        label: (
            c,
            w,
            f'best of {args.repeat} interleaved rounds, full 18 s',
            '' if dev is None else f'{dev:.1e}',
        )
        for label, (c, w, dev) in sims.items()
    }
    rows |= time_baselines(
        ode,
        max(1, args.repeat // 3),
        args.numpy_seconds,
        ref[:, 2:26],
        (c_ivp, w_ivp),
        nfev,
        t_ref,
    )
    freq = time_frequency_domain(comp)
    t_ctor = best_of(lambda: integrator.Simulator(comp), args.repeat)[0]
    compile_s = cold_compile_seconds()

    print('# Model benchmarks: time-domain kernel, generic integrators, frequency domain\n')
    print(f'{datetime.date.today().isoformat()}; {machine()}.  ')
    print(
        'Command: `PYTHONPATH=. python benchmarks/bench_model.py'
        + (f' --baseline {args.baseline}' if args.baseline else '')
        + '`  '
    )
    print(
        f'1-minute load average {os.getloadavg()[0]:.2f} at the start (the machine may be '
        f'shared): '
        'times are the best CPU time of the benchmark thread (preemption excluded; the best wall '
        'time is shown too), and the variants compared are timed in the same run.\n'
    )
    print(
        f'Paper scenario: motor on at t = 0 from rest, off at t = {T_OFF:g} s, {T_TOTAL:g} s at '
        f'{rate:g} Hz ({n_total} steps), one housing-point accelerometer, state every '
        f'{DECIMATION} steps. Deviation: max over the 24 structural states of max|x - x_ref| / '
        f'max|x_ref| against solve_ivp over the first {t_ref:g} s (the Simulator started with the '
        f'cylinder at P_D, as the ideal cycle is; see ideal_start_states).\n'
    )
    print(
        '| method | CPU ms for 18 s | x real time | ns/step | wall ms | how '
        '| deviation vs solve_ivp |'
    )
    print('|---|---:|---:|---:|---:|---|---|')
    for label, (cpu, wall, how, dev) in rows.items():
        print(
            f'| {label} | {cpu * 1e3:,.1f} | {T_TOTAL / cpu:,.0f} | {cpu / n_total * 1e9:,.0f} | '
            f'{wall * 1e3:,.1f} | {how} | {dev} |'
        )
    print('\nFrequency domain and modes (best CPU time of 20):\n')
    print('| call | ms |')
    print('|---|---:|')
    for label, t in freq.items():
        print(f'| {label} | {t * 1e3:.2f} |')
    print(
        f'\n`Simulator(comp)` construction (crank tables, expm, modal form; not in the times '
        f'above): {t_ctor * 1e3:.1f} ms. numba compilation of the Simulator kernels, cold (fresh '
        f'cache, separate process): {compile_s:.1f} s; with the cache, loading is part of the '
        f'first call (~0.2 s).'
    )


if __name__ == '__main__':
    main()
