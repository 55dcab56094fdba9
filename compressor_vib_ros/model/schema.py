"""Declarative parameter schema: every parameter carries a unit, a range and a description.

A parameter section is a frozen dataclass whose fields are declared with :func:`param`
(scalars, 3-vectors, 3x3 matrices, strings from a fixed set) or :func:`section` /
:func:`section_list` (nested sections). :func:`build` turns a plain mapping (parsed YAML)
into the dataclass and reports *every* problem it finds at once, each naming the key path,
the offending value and what was expected. Cross-field rules live in a section's optional
``check(self) -> list[tuple[key, message]]`` method.

The same metadata feeds the CLI's error messages and the ROS node's parameter descriptors,
so a parameter is described exactly once.
"""
from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import MISSING, dataclass, field
from typing import Any

import numpy as np

SCALAR, VECTOR3, MATRIX3, CHOICE, BOOL, INTEGER, NAME, PREFIX = (
    'scalar', 'vector3', 'matrix3', 'choice', 'bool', 'int', 'name', 'prefix')
_NAME_RE = re.compile(r'[A-Za-z][A-Za-z0-9_]{0,63}')
_PREFIX_RE = re.compile(r'(?:[A-Za-z][A-Za-z0-9_]*/){0,8}')


@dataclass(frozen=True)
class Spec:
    """What a field accepts: kind, unit, closed range [lo, hi], allowed choices, description."""

    kind: str
    unit: str
    lo: float
    hi: float
    description: str
    choices: tuple[str, ...] = ()

    def expected(self) -> str:
        """Human description of an acceptable value, e.g. ``'a number in [0, 1] 1'``."""
        if self.kind == CHOICE:
            return 'one of ' + ', '.join(repr(c) for c in self.choices)
        if self.kind == BOOL:
            return 'true or false'
        what = {SCALAR: 'a number', INTEGER: 'an integer', VECTOR3: 'a list of 3 numbers',
                MATRIX3: 'a 3x3 list of numbers'}[self.kind]
        return f'{what} in [{self.lo:g}, {self.hi:g}] {self.unit}'.rstrip()


def param(default: Any = MISSING, *, unit: str, lo: float = -math.inf, hi: float = math.inf,
          desc: str, kind: str = SCALAR, choices: tuple[str, ...] = ()) -> Any:
    """Declare a parameter field with its unit, closed range and one-line description."""
    spec = Spec(kind, unit, lo, hi, desc, choices)
    if isinstance(default, (list, np.ndarray)):
        value = tuple(tuple(r) if isinstance(r, (list, tuple)) else r for r in default)
        return field(default=value, metadata={'spec': spec})
    return field(default=default, metadata={'spec': spec})


def section(cls: type, *, desc: str, optional: bool = False) -> Any:
    """Declare a nested section (a dataclass). ``optional`` sections default to None."""
    meta = {'section': cls, 'desc': desc}
    if optional:
        return field(default=None, metadata=meta)
    return field(default_factory=lambda: None, metadata=meta | {'required': True})


def section_list(cls: type, *, desc: str, min_len: int = 0, max_len: int = 64) -> Any:
    """Declare a list of sections, e.g. the suspension springs."""
    return field(default=(), metadata={'section_list': cls, 'desc': desc,
                                       'min_len': min_len, 'max_len': max_len})


class ConfigError(ValueError):
    """Raised with the full list of problems found while building a configuration."""

    def __init__(self, problems: list[str], source: str = '<config>'):
        self.problems = list(problems)
        self.source = source
        lines = '\n'.join(f'  - {p}' for p in self.problems)
        super().__init__(f'{source}: {len(self.problems)} problem(s)\n{lines}')


def _convert(value: Any, spec: Spec) -> tuple[Any, str | None]:
    """Convert one raw value per its spec; returns (converted, problem-or-None)."""
    if spec.kind == CHOICE:
        if value in spec.choices:
            return value, None
        return None, f'got {value!r}, expected {spec.expected()}'
    if spec.kind == BOOL:
        return (value, None) if isinstance(value, bool) else (None, f'got {value!r}, expected true or false')
    if spec.kind in (NAME, PREFIX):
        pattern = _NAME_RE if spec.kind == NAME else _PREFIX_RE
        ok = isinstance(value, str) and pattern.fullmatch(value)
        return (value, None) if ok else (None, f'got {value!r}, expected {spec.expected()}')
    if spec.kind == INTEGER:
        if isinstance(value, bool) or not isinstance(value, int):
            return None, f'got {value!r}, expected {spec.expected()}'
        arr = np.array(float(value))
    else:
        shape = {SCALAR: (), VECTOR3: (3,), MATRIX3: (3, 3)}[spec.kind]
        if isinstance(value, str) and _looks_numeric(value):
            return None, (f'got the text {value!r}: YAML 1.1 reads exponents without a sign or dot as '
                          f'text, write e.g. 1.0e+3; expected {spec.expected()}')
        try:
            if isinstance(value, (str, bool)) or _has_bool(value):
                raise TypeError
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            return None, f'got {value!r}, expected {spec.expected()}'
        if arr.shape != shape:
            return None, f'got {value!r}, expected {spec.expected()}'
    if not np.all(np.isfinite(arr)):
        return None, f'got {value!r}: not finite, expected {spec.expected()}'
    if np.any(arr < spec.lo) or np.any(arr > spec.hi):
        return None, f'got {value!r}: out of range, expected {spec.expected()}'
    if spec.kind == INTEGER:
        return int(value), None
    if spec.kind == SCALAR:
        return float(arr), None
    return tuple(map(tuple, arr)) if arr.ndim == 2 else tuple(float(v) for v in arr), None


def _looks_numeric(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _has_bool(value: Any) -> bool:
    if isinstance(value, bool):
        return True
    if isinstance(value, (list, tuple)):
        return any(_has_bool(v) for v in value)
    return False


def build(cls: type, raw: Any, path: str, problems: list[str]) -> Any:
    """Build dataclass ``cls`` from mapping ``raw``; append problems as ``'path.key: msg'``."""
    if not isinstance(raw, dict):
        problems.append(f'{path or "<root>"}: expected a mapping, got {type(raw).__name__}')
        return None
    names = {f.name for f in dataclasses.fields(cls)}
    for key in raw:
        if key not in names:
            problems.append(f'{_join(path, str(key))}: unknown key (known: {", ".join(sorted(names))})')
    kwargs, ok = {}, True
    for f in dataclasses.fields(cls):
        key = _join(path, f.name)
        value, good = _build_field(f, raw, key, problems)
        ok &= good
        if good and value is not MISSING:
            kwargs[f.name] = value
    if not ok:
        return None
    obj = cls(**kwargs)
    for rel_key, message in getattr(obj, 'check', lambda: [])():
        problems.append(f'{_join(path, rel_key)}: {message}')
    return obj


def _build_field(f: dataclasses.Field, raw: dict, key: str, problems: list[str]) -> tuple[Any, bool]:
    meta = f.metadata
    present = f.name in raw
    if 'section' in meta:
        if not present:
            if meta.get('required'):
                problems.append(f'{key}: missing section ({meta["desc"]})')
                return None, False
            return MISSING, True
        obj = build(meta['section'], raw[f.name], key, problems)
        return obj, obj is not None
    if 'section_list' in meta:
        items = raw.get(f.name, [])
        if not isinstance(items, list) or not meta['min_len'] <= len(items) <= meta['max_len']:
            problems.append(f'{key}: expected a list of {meta["min_len"]}..{meta["max_len"]} entries '
                            f'({meta["desc"]}), got {items!r:.80}')
            return None, False
        built = [build(meta['section_list'], item, f'{key}[{i}]', problems) for i, item in enumerate(items)]
        return tuple(built), all(b is not None for b in built)
    spec: Spec = meta['spec']
    if not present:
        if f.default is MISSING:
            problems.append(f'{key}: missing, expected {spec.expected()} ({spec.description})')
            return None, False
        return MISSING, True
    value, problem = _convert(raw[f.name], spec)
    if problem:
        problems.append(f'{key}: {problem} ({spec.description})')
        return None, False
    return value, True


def _join(path: str, key: str) -> str:
    return f'{path}.{key}' if path else key


def describe(cls: type, prefix: str = '') -> list[tuple[str, Spec]]:
    """Flatten a schema into ``(dotted.key, Spec)`` rows (lists are described by entry 0)."""
    rows = []
    for f in dataclasses.fields(cls):
        key = _join(prefix, f.name)
        if 'section' in f.metadata:
            rows += describe(f.metadata['section'], key)
        elif 'section_list' in f.metadata:
            rows += describe(f.metadata['section_list'], key + '[i]')
        else:
            rows.append((key, f.metadata['spec']))
    return rows
