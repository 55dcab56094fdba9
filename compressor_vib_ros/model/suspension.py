"""The coupled 12-DOF kit + housing structure: mass, damping, stiffness, gyroscopic matrices.

Paper section 2.2, eq. 3-8. DOFs ``q = [kit x, y, z, rx, ry, rz, housing x, y, z, rx, ry, rz]``,
each body's translations at its own CoM, small rotations about O_ref's axes [m, rad].

A point r of a body with DOFs [u; theta] moves by ``d = u + theta x r_rel = T(r_rel) [u; theta]``
with ``T(r) = [I, -[r]x]`` (r_rel measured from the body's CoM). A link with stiffness
``k_g = k_lat I + (k_ax - k_lat) a a^T`` (a = unit axis, eq. 5's rotation ``R k R^T``) between
kit and housing at point r contributes ``G^T k_g G`` with ``G = [T_kit(r), -T_housing(r)]``;
a foot (housing to ground) uses ``G = [0, T_housing(r)]``. Damping is assembled the same way
with ``c = eta k / (2 pi f_ref)``.

The spinning rotor adds a gyroscopic term ``w G_gyro q'`` to eq. 8, with the rotor's polar
inertia I_R: the moment on the kit is ``-Omega x (I_R w z)``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .params import Compressor, Link

KIT, HOUSING = slice(0, 6), slice(6, 12)
DOF_NAMES = ('x', 'y', 'z', 'rx', 'ry', 'rz')


def skew(r) -> np.ndarray:
    """Cross-product matrix [r]x, so that ``skew(r) @ v == cross(r, v)``."""
    x, y, z = r
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def point_transform(r_rel) -> np.ndarray:
    """T (3x6): displacement of a point at ``r_rel`` from the CoM for body DOFs [u; theta]."""
    return np.hstack([np.eye(3), -skew(r_rel)])


def link_matrices(link: Link) -> tuple[np.ndarray, np.ndarray]:
    """3x3 stiffness [N/m] and viscous damping [N s/m] of a link in O_ref axes."""
    a = link.unit_axis
    k = link.lateral_stiffness * np.eye(3) + (link.axial_stiffness - link.lateral_stiffness) * np.outer(a, a)
    return k, k * (link.loss_factor / (2.0 * np.pi * link.reference_frequency))


def body_mass(mass: float, inertia) -> np.ndarray:
    """6x6 rigid-body mass matrix at the CoM (eq. 7's H for one body)."""
    h = np.zeros((6, 6))
    h[:3, :3] = mass * np.eye(3)
    h[3:, 3:] = np.asarray(inertia, dtype=float)
    return h


@dataclass(frozen=True)
class Structure:
    """Assembled matrices of eq. 8 (12x12) plus the gyroscopic matrix per unit shaft speed."""

    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray
    gyro: np.ndarray
    housing_cm: np.ndarray

    def housing_point(self, r) -> np.ndarray:
        """3x12 map from q to the displacement of housing point ``r`` (O_ref) [m/m, m/rad]."""
        g = np.zeros((3, 12))
        g[:, HOUSING] = point_transform(np.asarray(r, dtype=float) - self.housing_cm)
        return g

    @staticmethod
    def kit_point(r) -> np.ndarray:
        """3x12 map from q to the displacement of kit point ``r`` (O_ref)."""
        g = np.zeros((3, 12))
        g[:, KIT] = point_transform(np.asarray(r, dtype=float))
        return g


def _link_gather(link: Link, housing_cm: np.ndarray, grounded: bool) -> np.ndarray:
    """G (3x12): relative displacement across the link (kit minus housing, or housing vs ground)."""
    r = np.asarray(link.position, dtype=float)
    g = np.zeros((3, 12))
    if grounded:
        g[:, HOUSING] = point_transform(r - housing_cm)
    else:
        g[:, KIT] = point_transform(r)
        g[:, HOUSING] = -point_transform(r - housing_cm)
    return g


def assemble(comp: Compressor, links: dict[str, tuple[Link, ...]] | None = None) -> Structure:
    """Assemble M, C, K (eq. 8) and the gyroscopic matrix from a compressor description.

    ``links`` may override the link groups ``springs``, ``tubes``, ``feet`` (used by the
    optimiser to try new suspension geometries without rebuilding the whole description).
    """
    groups = {'springs': comp.springs, 'tubes': comp.tubes, 'feet': comp.feet} | (links or {})
    h_cm = np.asarray(comp.housing.cm, dtype=float)
    m = np.zeros((12, 12))
    m[KIT, KIT] = body_mass(comp.kit.mass, comp.kit.inertia)
    m[HOUSING, HOUSING] = body_mass(comp.housing.mass, comp.housing.inertia)
    k, c = np.zeros((12, 12)), np.zeros((12, 12))
    for name, group in groups.items():
        for link in group:
            g = _link_gather(link, h_cm, grounded=(name == 'feet'))
            kl, cl = link_matrices(link)
            k += g.T @ kl @ g
            c += g.T @ cl @ g
    gyro = np.zeros((12, 12))
    gyro[3, 4], gyro[4, 3] = comp.mechanism.rotor_inertia, -comp.mechanism.rotor_inertia
    return Structure(m, c, k, gyro, h_cm)


def rigid_base(structure: Structure) -> Structure:
    """The kit alone on its springs and tube, housing held fixed (Table 1's set-up): 6 DOF."""
    sel = KIT
    return Structure(structure.mass[sel, sel], structure.damping[sel, sel],
                     structure.stiffness[sel, sel], structure.gyro[sel, sel], structure.housing_cm)
