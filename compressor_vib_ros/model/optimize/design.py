"""Design variables and the suspension geometry they make (paper section 6).

Geometry convention
-------------------
Each spring's housing-side seat is fixed (in the baseline: the elastic centre minus half the
loaded length, straight down); the spring axis leaves it at the tilt ``phi`` and the kit-side
seat sits at the spring's top, ``seat + L1 a``; the elastic centre (the model's link position)
is the mid-point ``seat + (L1 / 2) a``. The kit keeps its height in the shell: a longer spring
is met by a lower kit-side bracket, so the elastic centre moves up by ``dL1 / 2``.
``L1 = L0 - delta`` with ``delta`` the spring's static compression under the kit's weight
(computed, not assumed: :func:`statics` makes ``FIXED_POINT_PASSES`` fixed-point passes between
the statics and the loaded length, exact at the baseline).

"Angular position" = tilt: the spring axis ``a = cos(phi) z - sin(phi) t`` turns by ``phi`` in
the vertical plane through the kit's vertical CoM axis and the spring's seat (``t`` = the
horizontal unit vector from that axis to the seat, turned by the azimuth ``psi`` about z when
that is a variable), ``phi > 0`` leaning the top toward the kit centre.

Design vector: lengths as ratios to each spring's baseline free length, angles in degrees, seat
offsets in millimetres, grommet-rate scales; a kind in ``Settings.shared`` has one value for all
springs. Arrays are vectorised over designs (leading axis S) and springs (n).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .settings import Settings
from .spring import SpringModel

FIXED_POINT_PASSES = (
    3  # statics <-> loaded length: pass 3 is within ~1e-5 of the converged sag and RMS
)
Z = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class Layout:
    """Names, bounds and slots ``(kind, start, count)`` of the design vector for ``n`` springs."""

    names: tuple[str, ...]
    bounds: tuple[tuple[float, float], ...]
    slots: tuple[tuple[str, int, int], ...]
    n: int

    @classmethod
    def of(cls, s: Settings, n: int) -> 'Layout':
        """The design vector of settings ``s`` (see the module doc)."""
        names, bounds, slots = [], [], []
        spring_bounds = {
            'length': [tuple(float(v) for v in s.length_range)],
            'tilt': [(-s.tilt_limit_deg, s.tilt_limit_deg)],
            'azimuth': [(-s.azimuth_limit_deg, s.azimuth_limit_deg)],
            'position': [(-1e3 * s.position_limit, 1e3 * s.position_limit)] * 2,
        }
        suffix = {
            'length': ['length_ratio'],
            'tilt': ['tilt_deg'],
            'azimuth': ['azimuth_deg'],
            'position': ['dx_mm', 'dy_mm'],
        }
        for kind in s.variables:
            start = len(names)
            if kind == 'feet':
                names += ['feet.axial_scale', 'feet.lateral_scale']
                bounds += [tuple(float(v) for v in s.feet_range)] * 2
            else:
                for who in ['*'] if kind in s.shared else [str(i) for i in range(n)]:
                    names += [f'springs[{who}].{x}' for x in suffix[kind]]
                    bounds += spring_bounds[kind]
            slots.append((kind, start, len(names) - start))
        return cls(tuple(names), tuple(bounds), tuple(slots), n)

    def baseline(self) -> np.ndarray:
        """The baseline design: length ratios and grommet scales 1, angles and offsets 0."""
        return np.array(
            [1.0 if n.endswith(('length_ratio', '_scale')) else 0.0 for n in self.names]
        )

    def unpack(self, x) -> dict:
        """Per-spring values of designs x (..., n_var): ``length`` ratio, ``tilt`` and ``azimuth``
        [deg] (each (..., n)), ``position`` offsets (..., n, 2) [mm], ``feet`` scales (..., 2).
        """
        x = np.asarray(x, dtype=float)
        lead = x.shape[:-1]
        out = {
            'length': np.ones(lead + (self.n,)),
            'tilt': np.zeros(lead + (self.n,)),
            'azimuth': np.zeros(lead + (self.n,)),
            'position': np.zeros(lead + (self.n, 2)),
            'feet': np.ones(lead + (2,)),
        }
        for kind, start, count in self.slots:
            seg = x[..., start : start + count]
            if kind == 'position':
                seg = seg.reshape(lead + (-1, 2))
            out[kind] = np.broadcast_to(seg, out[kind].shape)
        return out


def transforms(r: np.ndarray) -> np.ndarray:
    """T(r) = [I, -[r]x] for each r (..., 3) -> (..., 3, 6): d = u + theta x r."""
    t = np.zeros(r.shape[:-1] + (3, 6))
    t[..., 0, 0] = t[..., 1, 1] = t[..., 2, 2] = 1.0
    t[..., 0, 4], t[..., 0, 5] = r[..., 2], -r[..., 1]
    t[..., 1, 3], t[..., 1, 5] = -r[..., 2], r[..., 0]
    t[..., 2, 3], t[..., 2, 4] = r[..., 1], -r[..., 0]
    return t


@dataclass(frozen=True)
class Suspension:
    """The baseline springs as spring models on fixed housing seats with their tilt planes.

    Arrays per spring (n): calibrated wire, coil, pitch, G, c1, c2 (:class:`SpringModel`);
    baseline free length, static compression and axial rate; housing seats (n, 3); radial and
    tangential horizontal unit vectors (n, 3) of the tilt planes.
    """

    models: tuple[SpringModel, ...]
    base_free: np.ndarray
    base_delta: np.ndarray
    base_axial: np.ndarray
    seat: np.ndarray
    radial: np.ndarray
    tangent: np.ndarray

    @classmethod
    def calibrate(cls, springs, static_compression: np.ndarray, s: Settings) -> 'Suspension':
        """Spring models of the (vertical) baseline ``springs`` compressed by
        ``static_compression`` [m].
        """
        if any(abs(sp.unit_axis[2]) < 1 - 1e-9 for sp in springs):
            raise ValueError(
                'the baseline springs must be vertical (the spring model is calibrated on them)'
            )
        fitted = [
            SpringModel.calibrate(
                sp.axial_stiffness,
                sp.lateral_stiffness,
                float(dlt),
                s.coil_diameter,
                s.spring_index,
            )
            for sp, dlt in zip(springs, static_compression)
        ]
        free = np.array([l0 for _, l0 in fitted])
        pos = np.array([sp.position for sp in springs], dtype=float)
        r_xy = np.linalg.norm(pos[:, :2], axis=1)
        if np.any(r_xy < 1e-6):
            raise ValueError(
                "a spring on the kit's vertical CoM axis has no tilt plane (radial direction)"
            )
        radial = np.column_stack([pos[:, :2] / r_xy[:, None], np.zeros(len(pos))])
        return cls(
            tuple(m for m, _ in fitted),
            free,
            np.asarray(static_compression, dtype=float),
            np.array([sp.axial_stiffness for sp in springs]),
            pos - np.outer((free - static_compression) / 2, Z),
            radial,
            np.cross(Z, radial),
        )

    def _field(self, name: str) -> np.ndarray:
        return np.array([getattr(m, name) for m in self.models])

    def axes(self, tilt_deg: np.ndarray, azimuth_deg: np.ndarray) -> np.ndarray:
        """Unit spring axes (..., n, 3) for tilts and azimuths (..., n) [deg]."""
        tilt, azim = np.radians(tilt_deg), np.radians(azimuth_deg)
        d = np.cos(azim)[..., None] * self.radial + np.sin(azim)[..., None] * self.tangent
        return np.cos(tilt)[..., None] * Z - np.sin(tilt)[..., None] * d

    def rates(self, free: np.ndarray, loaded: np.ndarray | None = None):
        """(axial, lateral at ``loaded``, solid length) of springs of free length ``free`` [m] ->
        [N/m, N/m, m] (the formulas of :class:`SpringModel`, vectorised).
        """
        wire, coil = self._field('wire_diameter'), self._field('coil_diameter')
        n_act = (free - 2.0 * wire) / self._field('pitch')
        k_ax = self._field('shear_modulus') * wire**4 / (8.0 * coil**3 * n_act)
        k_lat = (
            None
            if loaded is None
            else k_ax / (self._field('c1') * (loaded / coil) ** 2 + self._field('c2'))
        )
        return k_ax, k_lat, (n_act + 2.0) * wire


def statics(susp: Suspension, v: dict, k_fixed_kit: np.ndarray, weight: np.ndarray) -> dict:
    """Springs and kit statics of designs ``v`` (:meth:`Layout.unpack`), housing held.

    Fixed point on the loaded length: start from the baseline's compression scaled by the rate
    (same load share), solve the kit's 6x6 statics under ``weight`` (6,) [N, N m] with the fixed
    links' kit block ``k_fixed_kit`` added, rebuild with that compression. Returns free and loaded
    length [m], axis, seat offset [m], rates k_ax, k_lat [N/m], solid length, elastic centres
    ``pos`` (S, n, 3), their kit transforms ``t_kit``, link stiffness ``kg`` (S, n, 3, 3), the
    kit's 6x6 stiffness ``k_kk`` and static displacement ``static`` (S, 6) [m, rad].
    """
    free = susp.base_free * v['length']
    axis = susp.axes(v['tilt'], v['azimuth'])
    off = 1e-3 * v['position']
    seat = susp.seat + np.concatenate([off, np.zeros(off.shape[:-1] + (1,))], axis=-1)
    k_ax, _, solid = susp.rates(free)
    aa = axis[..., :, None] * axis[..., None, :]
    delta = susp.base_delta * susp.base_axial / k_ax
    n_s = free.shape[0]
    for _ in range(FIXED_POINT_PASSES):
        loaded = free - delta
        k_lat = susp.rates(free, loaded)[1]
        pos = seat + 0.5 * loaded[..., None] * axis
        t_kit = transforms(pos)  # (S, n, 3, 6)
        kg = k_lat[..., None, None] * np.eye(3) + (k_ax - k_lat)[..., None, None] * aa
        k_kk = k_fixed_kit + (np.swapaxes(t_kit, -1, -2) @ kg @ t_kit).sum(axis=1)
        static = np.linalg.solve(k_kk, np.broadcast_to(weight[:, None], (n_s, 6, 1)))[..., 0]
        delta = -np.einsum('sna,snai,si->sn', axis, t_kit, static)
    return {
        'free': free,
        'loaded': loaded,
        'axis': axis,
        'seat': seat,
        'offset': off,
        'k_ax': k_ax,
        'k_lat': k_lat,
        'solid': solid,
        'pos': pos,
        't_kit': t_kit,
        'kg': kg,
        'k_kk': k_kk,
        'static': static,
    }
