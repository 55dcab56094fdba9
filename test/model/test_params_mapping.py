"""params.to_mapping: a compressor written as plain data reads back as the same compressor."""

import dataclasses as dc

import numpy as np
import yaml

from compressor_vib_ros.model import params


def test_mapping_round_trip_is_the_same_compressor(comp):
    raw = params.to_mapping(comp)
    assert params.from_mapping(raw) == comp
    assert params.from_mapping(yaml.safe_load(yaml.safe_dump(raw))) == comp  # YAML-safe types only


def test_numpy_values_become_python_numbers(comp):
    spring = dc.replace(
        comp.springs[0],
        axial_stiffness=np.float64(3000.0),
        position=tuple(np.array([0.05, 0.06, -0.05])),
    )
    raw = params.to_mapping(dc.replace(comp, springs=(spring,) + comp.springs[1:]))
    first = raw['springs'][0]
    assert type(first['axial_stiffness']) is float and first['axial_stiffness'] == 3000.0
    assert all(type(v) is float for v in first['position']) and isinstance(first['position'], list)
