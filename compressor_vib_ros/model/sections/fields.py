"""Field helpers the sections share: positions in O_ref and directions normalised on load."""

from __future__ import annotations

import dataclasses

import numpy as np

from ..schema import VECTOR3, known, param


def position(desc: str, default=dataclasses.MISSING):
    """A point in O_ref [m] (within 1 m of the kit centre of mass)."""
    return param(default, kind=VECTOR3, unit='m', lo=-1.0, hi=1.0, desc=desc)


def direction_problems(obj, name: str):
    """The check of a direction field: (name, message) if it has zero length."""
    if not known(obj, name):
        return
    v = getattr(obj, name)
    if not float(np.linalg.norm(v)) > 1e-9:  # not `<=`: a NaN length is one too
        yield name, f'direction {v!r} has zero length'


def normalised(obj, name: str) -> None:
    """Set the 3-vector field ``name`` of a frozen section to unit length (if it has a length)."""
    v = getattr(obj, name)
    n = float(np.linalg.norm(v)) if v is not None else 0.0
    if n > 1e-9:
        object.__setattr__(obj, name, tuple(float(c) / n for c in v))


def tagged(spec: dict, kinds: str) -> dict:
    """A shared parameter spec whose description names the fault kinds that use it."""
    return spec | {'desc': f'{spec["desc"]} ({kinds})'}
