"""The ``mechanism:`` section: slider-crank, crankshaft, rotor, shaft friction, main bearing."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..schema import VECTOR3, known, param

# A worn main bearing's knocking; shared by Mechanism and the bearing fault (sections/faults.py).
BEARING_NOISE = dict(
    unit='N',
    lo=0.0,
    hi=100.0,
    desc='RMS of the random journal-on-block impact force of a worn main bearing at the rated '
    'speed, in the plane normal to the shaft (proportional to the shaft speed; 0: none); time '
    'domain only',
)


@dataclass(frozen=True, kw_only=True)
class Mechanism:
    """Slider-crank, crankshaft, rotor (paper section 2.1, eq. 1-2, 10-11)."""

    bore: float = param(unit='m', lo=1e-3, hi=0.2, desc='cylinder bore D')
    crank_radius: float = param(unit='m', lo=1e-4, hi=0.1, desc='crank radius r (half stroke)')
    rod_length: float = param(
        unit='m', lo=1e-3, hi=0.5, desc='connecting-rod length L, centre to centre'
    )
    clearance_fraction: float = param(
        unit='1', lo=1e-4, hi=0.5, desc='clearance volume V_c as a fraction of the swept volume'
    )
    piston_mass: float = param(unit='kg', lo=0.0, hi=5.0, desc='piston + wrist pin mass')
    rod_mass: float = param(unit='kg', lo=0.0, hi=5.0, desc='connecting-rod mass')
    rod_cm_from_big_end: float = param(
        unit='1', lo=0.0, hi=1.0, desc='rod CoM distance from the big end, as a fraction of L'
    )
    rod_inertia: float = param(
        unit='kg m^2', lo=0.0, hi=1.0, desc='rod moment of inertia about its CoM (z)'
    )
    crank_pin_mass: float = param(
        unit='kg', lo=0.0, hi=5.0, desc='crank-pin (eccentric) mass at radius r'
    )
    counterweight_mass: float = param(unit='kg', lo=0.0, hi=5.0, desc='counterweight mass')
    counterweight_radius: float = param(
        unit='m', lo=0.0, hi=0.2, desc='counterweight CoM radius, opposite the pin'
    )
    counterweight_height: float = param(
        unit='m', lo=-0.5, hi=0.5, desc='counterweight CoM height z in O_ref'
    )
    rotor_inertia: float = param(
        unit='kg m^2', lo=1e-7, hi=1.0, desc='polar inertia of rotor + shaft about the crank axis'
    )
    crank_axis: tuple = param(
        kind=VECTOR3,
        unit='m',
        lo=-0.5,
        hi=0.5,
        desc='a point of the (vertical) crank axis in O_ref; its z is ignored',
    )
    crank_plane_height: float = param(
        unit='m', lo=-0.5, hi=0.5, desc='height z of the cylinder axis / crank-pin plane in O_ref'
    )
    piston_damping: float = param(
        unit='N s/m', lo=0.0, hi=1e3, desc='viscous piston-cylinder friction C_p'
    )
    bearing_friction: float = param(
        unit='N m s', lo=0.0, hi=1.0, desc='viscous bearing friction of the shaft'
    )
    boundary_friction: float = param(
        0.0,
        unit='N m',
        lo=0.0,
        hi=5.0,
        desc='dry (boundary-lubrication) friction torque T_c of the shaft line',
    )
    boundary_speed: float = param(
        1.0,
        unit='rad/s',
        lo=0.01,
        hi=100.0,
        desc='speed over which dry friction builds up: T_c tanh(w / w_c)',
    )
    static_friction: float = param(
        0.0,
        unit='N m',
        lo=0.0,
        hi=5.0,
        desc='breakaway torque of the shaft line at rest (Karnopp stick-slip; 0: none): '
        'a shaft at rest stays at rest while the torque on it is smaller',
    )
    stick_speed: float = param(
        0.01,
        unit='rad/s',
        lo=1e-6,
        hi=10.0,
        desc='speed below which a shaft that is not driven past static_friction sticks',
    )
    bearing_noise_force: float = param(0.0, **BEARING_NOISE)
    main_bearing_height: float = param(
        0.02,
        unit='m',
        lo=-0.5,
        hi=0.5,
        desc='height z in O_ref of the main journal bearing on the crank axis, '
        'where bearing_noise_force acts',
    )

    @property
    def lam(self) -> float:
        """Crank ratio lambda = r / L."""
        return self.crank_radius / self.rod_length

    @property
    def piston_area(self) -> float:
        """Piston area A = pi D^2 / 4 [m^2]."""
        return math.pi * self.bore**2 / 4.0

    @property
    def clearance_volume(self) -> float:
        """V_c [m^3] (eq. 11)."""
        return self.clearance_fraction * self.piston_area * 2.0 * self.crank_radius

    def check(self):
        if known(self, 'crank_radius', 'rod_length') and self.lam >= 1.0:
            yield (
                'crank_radius',
                (
                    f'crank ratio r/L = {self.lam:.3g} must be < 1 '
                    f'(r = {self.crank_radius} m, L = {self.rod_length} m)'
                ),
            )
