"""Modal analysis: natural frequencies, damping ratios and mode shapes labelled by dominant DOF.

Undamped modes solve ``K phi = w^2 M phi`` (``scipy.linalg.eigh``). Each mode is labelled by a
DOF from its kinetic-energy distribution ``phi_i (M phi)_i`` (unit-consistent for mixed
translations and rotations); labels are assigned one DOF per mode so that the summed energy
share is largest (``scipy.optimize.linear_sum_assignment``), which keeps two strongly coupled
modes (e.g. a 50/50 pitch-yaw pair) from both taking the same name. Damping ratios come from the complex eigenvalues of the
damped first-order system at zero shaft speed, matched to the undamped modes by frequency.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import eig, eigh
from scipy.optimize import linear_sum_assignment

from .suspension import DOF_NAMES, Structure


@dataclass(frozen=True)
class Mode:
    """One natural mode: frequency [Hz], damping ratio [1], dominant body/DOF and energy share."""

    frequency_hz: float
    damping_ratio: float
    body: str
    dof: str
    energy_share: float
    shape: np.ndarray


def _damping_ratios(s: Structure, freqs_hz: np.ndarray) -> np.ndarray:
    n = s.mass.shape[0]
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    minv = np.linalg.inv(s.mass)
    a[n:, :n], a[n:, n:] = -minv @ s.stiffness, -minv @ s.damping
    lam = eig(a, right=False)
    lam = lam[lam.imag > 0]
    zeta = np.empty_like(freqs_hz)
    for i, f in enumerate(freqs_hz):
        j = np.argmin(np.abs(np.abs(lam) - 2 * np.pi * f))
        zeta[i] = -lam[j].real / abs(lam[j])
    return zeta


def natural_modes(s: Structure, damping: bool = True) -> list[Mode]:
    """Natural modes of a structure (6-DOF rigid base or 12-DOF coupled), lowest first."""
    w2, phi = eigh(s.stiffness, s.mass)
    freqs = np.sqrt(np.clip(w2, 0.0, None)) / (2 * np.pi)
    zeta = _damping_ratios(s, freqs) if damping else np.zeros_like(freqs)
    energy = phi * (s.mass @ phi)
    energy = energy / energy.sum(axis=0)
    dof_of_mode = linear_sum_assignment(energy.T, maximize=True)[1]
    bodies = ('kit', 'housing')
    return [Mode(float(freqs[i]), float(zeta[i]), bodies[j // 6], DOF_NAMES[j % 6],
                 float(energy[j, i]), phi[:, i]) for i, j in enumerate(dof_of_mode)]
