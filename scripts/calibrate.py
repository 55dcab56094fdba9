"""Calibrate the default compressor's structural parameters against the paper's tables.

Fits, by bounded least squares (scipy.optimize.least_squares), the suspension, tube, feet,
inertia and asymmetry parameters that no paper publishes, so that with ``config/compressor.yaml``

* the kit's rigid-base natural frequencies match Table 1 (analytic column), and
* the housing top-centre displacement at the running speed (full model, order 1) matches
  Table 2 (analytic column; our axes x 3.8, y 2.4, z 2.7 um, GUIDE.md section 1),

while every parameter stays inside a physically plausible range (the bounds below, each with
its reason). The mechanism, gas cycle and motor are not fitted: the load harmonics are computed
once. Prints the fitted values and the residuals; ``--sensitivity`` prints d(amplitude)/d(param)
around the fit, the study behind the YAML comments.

    python scripts/calibrate.py [--config config/compressor.yaml] [--sensitivity]
"""
from __future__ import annotations

import argparse
import dataclasses as dc

import numpy as np
from scipy.optimize import least_squares

from compressor_vib_ros.model import harmonic, modal, params, suspension

TABLE1 = {'x': 5.1, 'y': 5.7, 'z': 8.2, 'rx': 13.2, 'ry': 14.0, 'rz': 14.4}
TABLE2 = np.array([3.8, 2.4, 2.7])  # um, our axes x, y, z
# name: (low, high, why)
BOUNDS = {
    'spring_axial': (2000.0, 6000.0, 'N/m, coil springs of 4-6 kg hermetic kits'),
    'spring_lateral': (1200.0, 5000.0, 'N/m, shear stiffness of short coil springs, 0.4-1.2x axial'),
    'spring_half_x': (0.040, 0.070, 'm, spring pattern must fit inside a ~0.16 m shell'),
    'spring_half_y': (0.045, 0.080, 'm'),
    'spring_z': (-0.080, -0.030, 'm, springs sit below the kit CoM'),
    'spring_dx': (-0.008, 0.008, 'm, kit CoM offset from the spring-pattern centre'),
    'spring_dy': (-0.008, 0.008, 'm'),
    'kit_ixx': (0.008, 0.018, 'kg m^2'), 'kit_iyy': (0.008, 0.018, 'kg m^2'),
    'kit_izz': (0.006, 0.016, 'kg m^2'),
    'tube_k': (300.0, 3000.0, 'N/m per direction, bent steel discharge tube'),
    'housing_cm_x': (-0.008, 0.008, 'm, shell CoM offset (terminal box, base plate)'),
    'housing_cm_y': (-0.008, 0.008, 'm'),
    'feet_vertical': (30e3, 120e3, 'N/m, rubber grommets'),
    'feet_horizontal': (15e3, 60e3, 'N/m'),
    'feet_dx': (-0.008, 0.008, 'm, grommet pattern offset from the shell CoM'),
    'sensor_z': (0.085, 0.130, 'm, top of the shell above the kit CoM'),
}
NAMES = list(BOUNDS)


def current(comp: params.Compressor) -> np.ndarray:
    """Read the fitted parameters off a compressor (springs assumed in a rectangle)."""
    sp = np.array([s.position for s in comp.springs])
    centre = sp.mean(axis=0)
    feet = np.array([f.position for f in comp.feet])
    inertia = np.diag(comp.kit.inertia)
    return np.array([comp.springs[0].axial_stiffness, comp.springs[0].lateral_stiffness,
                     np.abs(sp[:, 0] - centre[0]).mean(), np.abs(sp[:, 1] - centre[1]).mean(), centre[2],
                     centre[0], centre[1], *inertia, comp.tubes[0].axial_stiffness,
                     comp.housing.cm[0], comp.housing.cm[1], comp.feet[0].axial_stiffness,
                     comp.feet[0].lateral_stiffness, feet[:, 0].mean() - comp.housing.cm[0],
                     comp.sensors[0].position[2]])


def apply(comp: params.Compressor, v: np.ndarray) -> params.Compressor:
    """A compressor with the fitted parameters ``v`` (order of NAMES) written in."""
    p = dict(zip(NAMES, v))
    springs = tuple(dc.replace(s, position=(p['spring_dx'] + np.sign(s.position[0]) * p['spring_half_x'],
                                            p['spring_dy'] + np.sign(s.position[1]) * p['spring_half_y'],
                                            p['spring_z']),
                               axial_stiffness=p['spring_axial'], lateral_stiffness=p['spring_lateral'])
                    for s in comp.springs)
    tubes = tuple(dc.replace(t, axial_stiffness=p['tube_k'], lateral_stiffness=p['tube_k']) for t in comp.tubes)
    hcm = (p['housing_cm_x'], p['housing_cm_y'], comp.housing.cm[2])
    feet_cx = np.mean([f.position[0] for f in comp.feet]) - comp.housing.cm[0]
    feet = tuple(dc.replace(f, position=(f.position[0] - feet_cx + p['feet_dx'] + hcm[0] - comp.housing.cm[0],
                                         f.position[1], f.position[2]),
                            axial_stiffness=p['feet_vertical'], lateral_stiffness=p['feet_horizontal'])
                 for f in comp.feet)
    inertia = np.diag([p['kit_ixx'], p['kit_iyy'], p['kit_izz']])
    sensor = dc.replace(comp.sensors[0], position=(*comp.sensors[0].position[:2], p['sensor_z']))
    return dc.replace(comp, springs=springs, tubes=tubes, feet=feet,
                      kit=dc.replace(comp.kit, inertia=tuple(map(tuple, inertia))),
                      housing=dc.replace(comp.housing, cm=hcm), sensors=(sensor,) + comp.sensors[1:])


SEPARATION = 0.10  # coupled modes kept >= 10 % away from the running speed (no resonant fit)


def figures(comp: params.Compressor, loads: np.ndarray, speed: float) -> tuple[dict, np.ndarray, np.ndarray]:
    """Rigid-base modes {dof: Hz}, order-1 housing-point amplitudes [um], coupled modes [Hz]."""
    st = suspension.assemble(comp)
    modes = {m.dof: m.frequency_hz for m in modal.natural_modes(suspension.rigid_base(st), damping=False)}
    coupled = np.array([m.frequency_hz for m in modal.natural_modes(st, damping=False)])
    q = harmonic.solve_harmonics(st, loads[:1], speed)
    return modes, np.abs(q @ st.housing_point(comp.sensors[0].position).T)[0] * 1e6, coupled


def residuals(v, comp, loads, speed):
    modes, amp, coupled = figures(apply(comp, v), loads, speed)
    r_modes = [np.log(modes.get(d, 1e-3) / f) / 0.01 for d, f in TABLE1.items()]
    gap = np.abs(coupled / (speed / (2 * np.pi)) - 1.0)
    r_sep = np.clip(SEPARATION - gap, 0.0, None) / 0.002
    return np.array(r_modes + list(np.log(amp / TABLE2) / 0.05) + list(r_sep))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--config', default=None)
    ap.add_argument('--sensitivity', action='store_true')
    args = ap.parse_args()
    comp = params.load_compressor(args.config)
    orbit = harmonic.periodic_orbit(comp, comp.simulation.line_frequency)
    loads, speed = harmonic.load_harmonics(comp, orbit, 1), orbit.mean_speed
    lo, hi = np.array([BOUNDS[n][0] for n in NAMES]), np.array([BOUNDS[n][1] for n in NAMES])
    v0 = np.clip(current(comp), lo, hi)
    fit = least_squares(residuals, v0, bounds=(lo, hi), args=(comp, loads, speed), x_scale=(hi - lo),
                        diff_step=1e-4)
    modes, amp, coupled = figures(apply(comp, fit.x), loads, speed)
    for n, val in zip(NAMES, fit.x):
        at = ' (at bound)' if np.isclose(val, BOUNDS[n][0]) or np.isclose(val, BOUNDS[n][1]) else ''
        print(f'{n:16s} {val: .6g}{at}')
    print('modes', {d: round(f, 3) for d, f in modes.items()}, 'table 1', TABLE1)
    print('housing um', np.round(amp, 3), 'table 2', TABLE2)
    print('coupled modes Hz', np.round(coupled, 2), 'running', round(speed / (2 * np.pi), 3))
    if args.sensitivity:
        for i, n in enumerate(NAMES):
            v = fit.x.copy()
            v[i] += 0.05 * (hi[i] - lo[i])
            print(f'd amp / (5 % of range of {n:16s}) =', np.round(figures(apply(comp, v), loads, speed)[1] - amp, 3))


if __name__ == '__main__':
    main()
