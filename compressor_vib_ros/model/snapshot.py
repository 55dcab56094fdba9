"""Snapshots of a running model's mutable state, so that it can be recomputed from an earlier step.

A class lists the attributes that evolve while it runs in ``SNAPSHOT_FIELDS``; :func:`capture`
deep-copies them and :func:`restore` puts copies back (the snapshot stays usable for another
restore). Everything else (parameters, compiled tables, output matrices) is fixed while it runs:
a parameter change (``set_compressor``) is a barrier no restore may cross.
"""

from __future__ import annotations

import copy


def capture(obj, fields: tuple[str, ...]) -> dict:
    """Deep copies of ``obj``'s attributes ``fields``."""
    return {name: copy.deepcopy(getattr(obj, name)) for name in fields}


def restore(obj, saved: dict) -> None:
    """Put copies of a :func:`capture` back into ``obj``."""
    for name, value in saved.items():
        setattr(obj, name, copy.deepcopy(value))
