"""The coupled 12-DOF kit + housing structure: mass, damping, stiffness, gyroscopic matrices.

Paper section 2.2, eq. 3-8. DOFs ``q = [kit x, y, z, rx, ry, rz, housing x, y, z, rx, ry, rz]``,
each body's translations at its own CoM, small rotations about O_ref's axes [m, rad].

A point r of a body with DOFs [u; theta] moves by ``d = u + theta x r_rel = T(r_rel) [u; theta]``
with ``T(r) = [I, -[r]x]`` (r_rel measured from the body's CoM). A link with stiffness
``k_g = k_lat I + (k_ax - k_lat) a a^T`` (a = unit axis, eq. 5's rotation ``R k R^T``) between
kit and housing at point r contributes ``G^T k_g G`` with ``G = [T_kit(r), -T_housing(r)]``;
a foot (housing to ground) uses ``G = [0, T_housing(r)]``. Each link's loss factor is
hysteretic (:mod:`damping`): its pattern ``G^T k_g G`` is split into the relaxed stiffness and
the Maxwell branches by the link's weights, assembled into ``K_e`` and ``K_j``. ``stiffness`` is
the nominal ``sum G^T k_g G``, every link at its reference frequency. The only viscous term is the
kit-in-oil drag (:class:`~compressor_vib_ros.model.params.OilDrag`) on the kit's velocity
relative to the housing at the kit CoM.

The spinning rotor adds a gyroscopic term ``w G_gyro q'`` to eq. 8, with the rotor's polar
inertia I_R: the moment on the kit is ``-Omega x (I_R w z)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import damping as hysteresis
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


def link_stiffness(link: Link) -> np.ndarray:
    """3x3 stiffness [N/m] of a link in O_ref axes at its reference frequency (eq. 5)."""
    a = link.unit_axis
    return link.lateral_stiffness * np.eye(3) + (
        link.axial_stiffness - link.lateral_stiffness
    ) * np.outer(a, a)


def body_mass(mass: float, inertia) -> np.ndarray:
    """6x6 rigid-body mass matrix at the CoM (eq. 7's H for one body)."""
    h = np.zeros((6, 6))
    h[:3, :3] = mass * np.eye(3)
    h[3:, 3:] = np.asarray(inertia, dtype=float)
    return h


@dataclass(frozen=True)
class Structure:
    """Assembled matrices of eq. 8 (n x n, n = 12 or 6) plus the gyroscopic matrix per unit
    shaft speed.

    ``stiffness`` [N/m] is nominal (each link at its reference frequency), ``damping`` [N s/m]
    the viscous kit-in-oil drag; the hysteretic links are ``relaxed`` (K_e) and ``branches``
    (K_j, N x n x n) of :mod:`damping`, whose :meth:`dynamic_stiffness` both domains solve.
    """

    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray
    gyro: np.ndarray
    housing_cm: np.ndarray
    relaxed: np.ndarray
    branches: np.ndarray

    def dynamic_stiffness(self, w) -> np.ndarray:
        """Complex dynamic stiffness (len(w), n, n) [N/m] at angular frequencies ``w`` [rad/s]."""
        return hysteresis.dynamic_stiffness(self.relaxed, self.branches, w)

    def state_space(self) -> tuple[np.ndarray, np.ndarray]:
        """X' = A x + B u with x = [q; q'; internal variables], u the kit load (6)."""
        return hysteresis.state_space(self.mass, self.damping, self.relaxed, self.branches, KIT)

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
    """G (3x12): relative displacement across the link (kit minus housing, or housing vs
    ground).
    """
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
    k = np.zeros((12, 12))
    split = np.zeros((1 + len(hysteresis.RELAXATION_HZ), 12, 12))  # K_e, K_1..K_N
    for name, group in groups.items():
        for link in group:
            g = _link_gather(link, h_cm, grounded=(name == 'feet'))
            pattern = g.T @ link_stiffness(link) @ g
            k += pattern
            split += (
                hysteresis.weights(link.loss_factor, link.reference_frequency)[:, None, None]
                * pattern
            )
    gyro = np.zeros((12, 12))
    gyro[3, 4], gyro[4, 3] = comp.mechanism.rotor_inertia, -comp.mechanism.rotor_inertia
    return Structure(m, oil_drag_matrix(comp), k, gyro, h_cm, split[0], split[1:])


def oil_drag_matrix(comp: Compressor) -> np.ndarray:
    """Viscous kit-in-oil drag (12x12) [N s/m, N m s/rad] on the kit's velocity relative to the
    housing at the kit CoM (translations, then rotations).
    """
    d = comp.oil_drag
    g = np.zeros((6, 12))
    g[:, KIT] = np.eye(6)
    g[:3, HOUSING] = -point_transform(-np.asarray(comp.housing.cm, dtype=float))
    g[3:, 9:] = -np.eye(3)
    return g.T @ np.diag([d.translational] * 3 + [d.rotational] * 3) @ g


def rigid_base(structure: Structure) -> Structure:
    """The kit alone on its springs and tube, housing held fixed (Table 1's set-up): 6 DOF."""
    sel = KIT
    return Structure(
        structure.mass[sel, sel],
        structure.damping[sel, sel],
        structure.stiffness[sel, sel],
        structure.gyro[sel, sel],
        structure.housing_cm,
        structure.relaxed[sel, sel],
        structure.branches[:, sel, sel],
    )
