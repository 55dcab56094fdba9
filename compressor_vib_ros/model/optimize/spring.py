"""Helical compression spring of fixed wire, coil and pitch (paper section 6: "each spring's
length").

A spring with ends closed and ground, wire diameter d, mean coil diameter D, shear modulus G,
Poisson ratio nu, ``n`` active coils at a fixed pitch p:

* free length ``L0 = n p + 2 d`` (two inactive end coils), solid length ``Ls = (n + 2) d``;
* axial rate ``k_ax = G d^4 / (8 D^3 n)``: with d, D, p fixed, ``n = (L0 - 2 d) / p``, so a longer
  spring is a softer one, ``k_ax ~ 1 / (L0 - 2 d)``;
* lateral rate of the spring with both ends held parallel (guided), as a Timoshenko beam of the
  loaded length ``L1`` with the equivalent rigidities of a coil spring (Haringx 1949; Timoshenko
  & Gere, *Theory of elastic stability*, 1961, buckling of helical springs): shear
  ``S = E I L1 / (pi n R^3)``, bending ``B = E I L1 / (pi n R (2 + nu))``, ``I = pi d^4 / 64``,
  ``R = D / 2``. With ``1 / k_lat = L1^3 / (12 B) + L1 / S`` this is

      k_lat / k_ax = 1 / (c1 (L1 / D)^2 + c2),
      c1 = (2 + nu) / (6 (1 + nu)),  c2 = 1 / (2 (1 + nu))

  (c1 = 0.295, c2 = 0.385 for steel) -- the form of Wahl's lateral-rate formula. The axial
  preload's reduction of the lateral rate is not modelled: a baseline spring carries ~13 N, about
  8 % of the buckling load of the shear-flexible equivalent beam (``P_E / (1 + P_E / S)`` with
  ``P_E = 4 pi^2 B / L1^2``, ~170 N). The calibration absorbs that factor at the baseline (it
  reproduces the configured lateral rate); only its change with length and tilt is neglected.

Calibration (:meth:`SpringModel.calibrate`): with D (default 20 mm) and the spring index D/d
(default 9) chosen, the baseline spring's ``k_lat / k_ax`` fixes its loaded length, its axial
rate fixes n and its static compression under the kit's weight fixes L0 and with it the pitch.
Each baseline spring therefore comes out of the model exactly, at its baseline length.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SpringModel:
    """Helical compression spring, ends closed and ground, fixed wire, coil and pitch
    (module doc).
    """

    wire_diameter: float  # d [m]
    coil_diameter: float  # D, mean [m]
    pitch: float  # p [m]
    shear_modulus: float = 79.3e9  # G [Pa], spring steel
    poisson: float = 0.3  # nu [1]
    inactive_coils: float = 2.0  # closed-and-ground ends

    @property
    def c1(self) -> float:
        """Bending term of the lateral-rate ratio, (2 + nu) / (6 (1 + nu)) [1]."""
        return (2.0 + self.poisson) / (6.0 * (1.0 + self.poisson))

    @property
    def c2(self) -> float:
        """Shear term of the lateral-rate ratio, 1 / (2 (1 + nu)) [1]."""
        return 1.0 / (2.0 * (1.0 + self.poisson))

    def active_coils(self, free_length):
        """N = (L0 - 2 d) / p [1] for free length L0 [m]."""
        return (np.asarray(free_length) - self.inactive_coils * self.wire_diameter) / self.pitch

    def axial(self, free_length):
        """Axial rate G d^4 / (8 D^3 n) [N/m]."""
        return (
            self.shear_modulus
            * self.wire_diameter**4
            / (8.0 * self.coil_diameter**3 * self.active_coils(free_length))
        )

    def lateral(self, free_length, loaded_length):
        """Lateral rate, both ends guided, at the loaded length L1 [m] -> [N/m]."""
        ratio = 1.0 / (self.c1 * (np.asarray(loaded_length) / self.coil_diameter) ** 2 + self.c2)
        return self.axial(free_length) * ratio

    def solid_length(self, free_length):
        """Ls = (n + 2) d [m]."""
        return (self.active_coils(free_length) + self.inactive_coils) * self.wire_diameter

    @classmethod
    def calibrate(
        cls,
        axial: float,
        lateral: float,
        static_compression: float,
        coil_diameter: float = 0.020,
        spring_index: float = 9.0,
        shear_modulus: float = 79.3e9,
        poisson: float = 0.3,
    ) -> tuple['SpringModel', float]:
        """The spring that has rates (axial, lateral) [N/m] under its static load: (model, L0 [m]).

        ``lateral / axial`` gives the loaded length ``L1 = D sqrt((axial / lateral - c2) / c1)``,
        ``axial`` the active coils, ``L0 = L1 + static_compression`` the pitch. ValueError when
        no spring of this coil diameter has the ratio, or its coils would be solid.
        """
        probe = cls(coil_diameter / spring_index, coil_diameter, 1.0, shear_modulus, poisson)
        x = axial / lateral - probe.c2
        if not (axial > 0 and lateral > 0 and x > 0):
            raise ValueError(
                f'no helical spring has k_lat / k_ax = {lateral / axial:.3g} '
                f'(at most {1 / probe.c2:.3g} for nu = {poisson})'
            )
        loaded = coil_diameter * math.sqrt(x / probe.c1)
        d = probe.wire_diameter
        n = shear_modulus * d**4 / (8.0 * coil_diameter**3 * axial)
        free = loaded + static_compression
        model = cls(
            d, coil_diameter, (free - probe.inactive_coils * d) / n, shear_modulus, poisson
        )
        if model.solid_length(free) >= loaded:
            raise ValueError(
                f'calibrated spring is solid under its static load (L1 = {loaded * 1e3:.1f} mm, '
                f'Ls = {model.solid_length(free) * 1e3:.1f} mm); use a larger spring index'
            )
        return model, free
