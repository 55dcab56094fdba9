"""Shared fixtures: the default compressor and small builders for analytic test cases."""
import dataclasses as dc
import os

import pytest

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

from compressor_vib_ros.model import params  # noqa: E402


@pytest.fixture(scope='session')
def comp() -> params.Compressor:
    return params.load_compressor()


def link(position, axial, lateral, axis=(0.0, 0.0, 1.0), loss=0.0, f_ref=10.0) -> params.Link:
    return params.Link(position=tuple(position), axis=tuple(axis), axial_stiffness=axial,
                       lateral_stiffness=lateral, loss_factor=loss, reference_frequency=f_ref)


def replace(obj, **kw):
    return dc.replace(obj, **kw)
