"""Reading the project's spec files (scenarios, sweeps): mappings that know their lines, and
the checks whose problems name the line and key.

Problems are collected (``problems``, a list of ``'line N: key: ...'`` texts) so that a file's
every problem is reported at once, as the compressor files' are (:mod:`..model.params`).
"""

from __future__ import annotations

import math
import re

import yaml

#: one token of a dotted compressor key: ``name`` or ``name[index]``
PATH_TOKEN = re.compile(r'([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?')


class LineLoader(yaml.SafeLoader):
    """Safe loader that records the 1-based line of every mapping under ``__line__``."""

    def construct_mapping(self, node, deep=False):
        mapping = super().construct_mapping(node, deep=deep)
        mapping['__line__'] = node.start_mark.line + 1
        return mapping


def number(value, key, line, problems, lo=-math.inf, hi=math.inf) -> float:
    """``value`` as a float if it is a finite number in [lo, hi]; else NaN, and a problem
    ``line <line>: <key>: ...`` appended to ``problems``.
    """
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float))
        or not math.isfinite(value)
        or not lo <= value <= hi
    ):
        problems.append(
            f'line {line}: {key}: got {value!r}, expected a number in [{lo:g}, {hi:g}]'
        )
        return math.nan
    return float(value)


def strip_lines(value):
    """The value without the loader's ``__line__`` marks (nested mappings of a ``set``)."""
    if isinstance(value, dict):
        return {k: strip_lines(v) for k, v in value.items() if k != '__line__'}
    if isinstance(value, list):
        return [strip_lines(v) for v in value]
    return value
