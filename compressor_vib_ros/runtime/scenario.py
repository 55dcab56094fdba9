"""Scenarios: small YAML files of timed events that drive an offline run.

Format::

    name: paper
    description: start at t = 0, steady state, motor off at t = 10 s
    duration: 18.0                      # s
    events:
      - {at: 0.0, motor: true}          # motor on / off
      - {at: 5.0, line_frequency: 50}   # line-frequency step [Hz]
      - {at: 6.0, line_frequency_ramp: {to: 60.0, duration: 2.0}}   # linear ramp [Hz, s]
      - {at: 9.0, set: {'springs[0].axial_stiffness': 1500.0}}  # parameter change (quote [ ] keys)

Each event has ``at`` [s] and exactly one action. A parameter change edits the compressor's
configuration by key path and re-validates it. Every problem is reported with the file, line
and key. A ramp is one event: the kernel follows it per step (``Simulator.ramp_line``).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..model import params
from ..model.line import LINE_RANGE
from ..model.schema import ConfigError
from .spec_reading import PATH_TOKEN, LineLoader, number, strip_lines

ACTIONS = ('motor', 'line_frequency', 'line_frequency_ramp', 'set')


@dataclass(frozen=True)
class Event:
    """One timed input: ``kind`` in motor / line_frequency / set, applied at ``at`` [s]."""

    at: float
    kind: str
    value: Any
    line: int


@dataclass(frozen=True)
class Scenario:
    """A named, validated sequence of events over ``duration`` seconds."""

    name: str
    description: str
    duration: float
    events: tuple[Event, ...]
    source: str


def load_scenario(path: str | Path, raw_config: dict | None = None) -> Scenario:
    """Load and validate a scenario file; ``raw_config`` (the compressor mapping) checks
    ``set``.
    """
    path = Path(path)
    # the compressor files' hardened reader: size limit, UTF-8, alias bombs and recursive
    # aliases refused before anything walks the document, duplicate keys reported
    text = params.read_text(path, 'a scenario')
    doc, problems = params.parse_yaml(text, str(path), loader_class=LineLoader)
    if problems:
        raise ConfigError(problems, str(path))
    return parse_scenario(doc, str(path), raw_config)


def parse_scenario(doc: Any, source: str, raw_config: dict | None = None) -> Scenario:
    """Validate a parsed scenario document (see the module docstring); raise ConfigError."""
    problems: list[str] = []
    if not isinstance(doc, dict):
        raise ConfigError(['expected a mapping with name, duration and events'], source)
    line = doc.pop('__line__', 1)
    for key in doc.keys() - {'name', 'description', 'duration', 'events'}:
        problems.append(
            f'line {line}: unknown key {key!r} (known: name, description, duration, events)'
        )
    duration = number(doc.get('duration'), 'duration', line, problems, lo=1e-3, hi=1e6)
    events_raw = doc.get('events', [])
    if not isinstance(events_raw, list):
        problems.append(f'line {line}: events: expected a list of events')
        events_raw = []
    events = []
    for item in events_raw:
        events += _parse_event(item, duration, raw_config, problems)
    if problems:
        raise ConfigError(problems, source)
    events.sort(key=lambda e: e.at)
    return Scenario(
        str(doc.get('name', Path(source).stem)),
        str(doc.get('description', '')),
        duration,
        tuple(events),
        source,
    )


def _parse_event(item, duration, raw_config, problems) -> list[Event]:
    if not isinstance(item, dict):
        problems.append(f'events: expected a mapping like {{at: 0.0, motor: true}}, got {item!r}')
        return []
    line = item.pop('__line__')
    actions = [k for k in item if k in ACTIONS]
    unknown = [k for k in item if k not in ACTIONS and k != 'at']
    if unknown:
        problems.append(f'line {line}: unknown key(s) {unknown} (actions: {", ".join(ACTIONS)})')
    if len(actions) != 1:
        problems.append(
            f'line {line}: an event needs exactly one action of {", ".join(ACTIONS)}, '
            f'got {actions}'
        )
        return []
    at = number(
        item.get('at'),
        'at',
        line,
        problems,
        lo=0.0,
        hi=duration if math.isfinite(duration) else 1e6,
    )
    kind, value = actions[0], item[actions[0]]
    if kind == 'motor':
        if not isinstance(value, bool):
            problems.append(f'line {line}: motor: got {value!r}, expected true or false')
        return [Event(at, kind, value, line)]
    if kind == 'line_frequency':
        return [Event(at, kind, number(value, kind, line, problems, *LINE_RANGE), line)]
    if kind == 'line_frequency_ramp':
        return _ramp(at, value, line, problems)
    return [Event(at, 'set', _parse_set(value, line, raw_config, problems), line)]


def _ramp(at, value, line, problems) -> list[Event]:
    """A ramp as one event, value (to [Hz], duration [s]): it starts from the frequency in force
    at ``at``.
    """
    if not isinstance(value, dict) or value.keys() - {'__line__'} != {'to', 'duration'}:
        problems.append(
            f'line {line}: line_frequency_ramp: expected {{to: Hz, duration: s}}, got {value!r}'
        )
        return []
    to = number(value['to'], 'line_frequency_ramp.to', line, problems, *LINE_RANGE)
    span = number(value['duration'], 'line_frequency_ramp.duration', line, problems, 0.0, 1e5)
    if not (math.isfinite(to) and math.isfinite(span)):
        return []
    return [Event(at, 'line_frequency_ramp', (to, span), line)]


def _parse_set(value, line, raw_config, problems) -> dict:
    if not isinstance(value, dict) or len(value) <= 1:
        problems.append(f'line {line}: set: expected a mapping of parameter paths to values')
        return {}
    changes = strip_lines({k: v for k, v in value.items() if k != '__line__'})
    if raw_config is not None:
        try:
            apply_changes(raw_config, changes, f'line {line}')
        except ConfigError as exc:
            problems += [f'line {line}: set: {p}' for p in exc.problems]
    return changes


def apply_changes(raw_config: dict, changes: dict, source: str) -> tuple[dict, params.Compressor]:
    """``raw_config`` with ``{'a.b[2].c': value}`` edits applied, and its validated compressor."""
    raw = copy.deepcopy(raw_config)
    problems = []
    for path, value in changes.items():
        try:
            _assign(raw, str(path), value)
        except (KeyError, IndexError, TypeError) as exc:
            problems.append(f'{path}: no such parameter ({exc})')
    if problems:
        raise ConfigError(problems, source)
    return raw, params.from_mapping(raw, source)


def _assign(raw: dict, path: str, value) -> None:
    tokens = path.split('.')
    node = raw
    for i, token in enumerate(tokens):
        m = PATH_TOKEN.fullmatch(token)
        if not m:
            raise KeyError(token)
        key, index = m.group(1), m.group(2)
        last = i == len(tokens) - 1
        if index is None:
            if last:
                node[key] = value
            else:
                node = node.setdefault(key, {})  # optional sections may be absent from the file
        else:
            seq = node[key]
            if last:
                seq[int(index)] = value
            else:
                node = seq[int(index)]
