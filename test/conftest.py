"""Shared fixtures: the default compressor and small builders for analytic test cases."""
import dataclasses as dc
import math
import os

import numpy as np
import pytest

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

from compressor_vib_ros.model import params  # noqa: E402


@pytest.fixture(scope='session')
def comp() -> params.Compressor:
    return params.load_compressor()


def _housing_rms(comp: params.Compressor, line_hz: float, orders: int = 10) -> float:
    """Housing RMS displacement at the sensors [m] from the model's own harmonic solution (the
    suspension optimiser's objective, re-derived)."""
    from compressor_vib_ros.model import harmonic, suspension
    st = suspension.assemble(comp)
    hr = harmonic.harmonic_response(comp, orders, line_hz, structure=st)
    amp2 = [np.abs(hr.point(st.housing_point(s.position))) ** 2 for s in comp.sensors]
    return math.sqrt(sum(a.sum() for a in amp2) / (2 * len(amp2)))


@pytest.fixture(scope='session')
def housing_rms():
    """:func:`_housing_rms` for the optimiser's tests (model and tools)."""
    return _housing_rms


def link(position, axial, lateral, axis=(0.0, 0.0, 1.0), loss=0.0, f_ref=10.0) -> params.Link:
    return params.Link(position=tuple(position), axis=tuple(axis), axial_stiffness=axial,
                       lateral_stiffness=lateral, loss_factor=loss, reference_frequency=f_ref)


def replace(obj, **kw):
    return dc.replace(obj, **kw)
