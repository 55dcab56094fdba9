"""Sweep specifications: a grid of labelled runs of one scenario (no ROS imports).

Format (every problem is reported with the file, line and key, like scenario files)::

    name: unbalance_study
    base: default                 # compressor YAML ('default': the packaged one), relative to
                                  # this file
    scenario: paper               # a shipped scenario name or a file relative to this file
    duration: 12.0                # optional override [s]
    features_window: [6.0, 10.0]  # [start, end) of the features [s], inside the duration
    seeds: [1, 2, 3]              # noise and unit seeds; every grid point runs once per seed
    grid:                         # full factorial, keys in file order, seeds innermost
      faults:                     # fault lists (validated per run:
                                  # a bad entry fails that run only)
        - []
        - [{kind: unbalance, counterweight_error: -0.3}]
      line_frequency: [50.0, 60.0]            # [Hz] -> simulation.line_frequency
      'springs[0].axial_stiffness': [3000.0]  # any dotted compressor key (values checked here)
    scatter:                      # unit-to-unit variation: dotted key -> relative 1-sigma
      springs.axial_stiffness: 0.05   # a list section without [i]: each entry gets its own draw
      feet.axial_stiffness: 0.10
    bags: true                    # write each run's MCAP (false: features only)
    bag_compression: zstd         # optional: zstd (default), lz4 (~20 % larger), none
    bag_zstd_level: -2            # optional: zstd's level, -7..22 (default: the sweep
                                  # writer's, bag.fast_writer.ZSTD_LEVEL)

Scatter: each concrete key (``springs[2].axial_stiffness``) is the base value times
``1 + sigma z``, ``z`` a standard normal drawn from ``SeedSequence([seed, crc32(key)])``: the same
seed is the same unit in every grid point (paired healthy/faulty comparisons), and adding a key
leaves the others' draws unchanged.

A run's id hashes everything it depends on (base mapping, scenario, duration, window, grid
point, seed, scatter, bags and their compression), so a rerun of the same spec finds its finished
runs.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import itertools
import json
import math
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..model import params
from ..model.line import LINE_RANGE
from ..model.schema import ConfigError
from .scenario import Scenario, apply_changes, load_scenario
from .spec_reading import PATH_TOKEN, LineLoader, number, strip_lines

KEYS = (
    'name',
    'base',
    'scenario',
    'duration',
    'features_window',
    'seeds',
    'grid',
    'scatter',
    'bags',
    'bag_compression',
    'bag_zstd_level',
)
COMPRESSIONS = ('zstd', 'lz4', 'none')
ZSTD_LEVELS = (-7, 22)  # bag_zstd_level's range: zstd's fast levels up to its strongest
SCENARIO_DIR = params.default_config_path().parent / 'scenarios'
LINE_KEY = 'simulation.line_frequency'
MAX_SIGMA = 0.5  # relative 1-sigma of a scatter key
MAX_SEED = 2**31 - 1
MAX_RUNS = 1_000_000


def _key_line_loader(lines: dict) -> type:
    """The scenario files' loader, also noting each key's line in
    ``lines[mapping's line, key]``.
    """

    class Loader(LineLoader):
        def construct_mapping(self, node, deep=False):
            mapping = super().construct_mapping(node, deep=deep)
            for key_node, _ in node.value:
                lines[mapping['__line__'], self.construct_object(key_node)] = (
                    key_node.start_mark.line + 1
                )
            return mapping

    return Loader


@dataclass(frozen=True)
class Run:
    """One run: ``labels`` are its index columns (grid and scatter values by key, faults as JSON
    text), ``changes`` the dotted compressor edits that make it (``apply_changes``).
    """

    run_id: str
    seed: int
    labels: dict[str, Any]
    changes: dict[str, Any]


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep: shared inputs of every run, and the runs (:meth:`runs`)."""

    name: str
    raw: dict
    scenario: Scenario
    window: tuple[float, float]
    seeds: tuple[int, ...]
    grid: tuple[tuple[str, tuple], ...]
    scatter: tuple[tuple[str, float, float], ...]  # (concrete key, sigma, base value)
    bags: bool
    source: str
    bag_compression: str = 'zstd'
    bag_zstd_level: int | None = None  # None: the writer's default

    def runs(self) -> list[Run]:
        """Every grid point x seed, in index order."""
        keys = [k for k, _ in self.grid]
        out = []
        for values in itertools.product(*(v for _, v in self.grid)):
            for seed in self.seeds:
                out.append(self._run(dict(zip(keys, values)), seed))
        return out

    def _run(self, point: dict, seed: int) -> Run:
        labels = {
            'line_frequency': float(self.raw.get('simulation', {}).get('line_frequency', 60.0)),
            'faults': _json(self.raw.get('faults', [])),
        }
        changes = {}
        for key, value in point.items():
            changes[LINE_KEY if key == 'line_frequency' else key] = value
            labels[key] = (
                _json(value) if key == 'faults' or isinstance(value, (list, dict)) else value
            )
        draws = scatter_values(self.scatter, seed)
        changes |= draws
        labels |= draws
        ident = {'sweep': self.digest, 'point': point, 'seed': seed}
        run_id = hashlib.sha256(_json(ident).encode()).hexdigest()[:16]
        return Run(run_id, seed, labels, changes)

    @functools.cached_property
    def digest(self) -> str:
        """Hash of the inputs shared by every run."""
        shared = {
            'raw': self.raw,
            'scenario': repr(self.scenario.events),
            'duration': self.scenario.duration,
            'window': self.window,
            'scatter': self.scatter,
            'bags': self.bags,
            'bag_compression': self.bag_compression,
            'bag_zstd_level': self.bag_zstd_level,
        }
        return hashlib.sha256(_json(shared).encode()).hexdigest()


def _json(value) -> str:
    """Canonical JSON text (sorted keys, no spaces)."""
    return json.dumps(value, sort_keys=True, separators=(',', ':'), default=repr)


def scatter_values(scatter, seed: int) -> dict[str, float]:
    """The unit's drawn values: base x (1 + sigma z) per concrete key (see the module
    docstring).
    """
    out = {}
    for key, sigma, base in scatter:
        z = np.random.default_rng(
            np.random.SeedSequence([seed, zlib.crc32(key.encode())])
        ).standard_normal()
        out[key] = float(base * (1.0 + sigma * z))
    return out


# --- loading ------------------------------------------------------------------------------------


def load_sweep(path: str | Path) -> SweepSpec:
    """Load and validate a sweep file; ConfigError lists every problem with its line."""
    path = Path(path)
    text = params.read_text(path, 'a sweep specification')
    lines: dict = {}
    doc, problems = params.parse_yaml(text, str(path), loader_class=_key_line_loader(lines))
    if problems:
        raise ConfigError(problems, str(path))
    return parse_sweep(doc, path, lambda at, key: lines.get((at, key), at))


def parse_sweep(doc: Any, path: Path, line_of=lambda at, key: at) -> SweepSpec:
    """Validate a parsed sweep document (see the module docstring); raise ConfigError.

    ``line_of(line, key)``: the line of ``key`` in the mapping that starts at ``line``.
    """
    source = str(path)
    if not isinstance(doc, dict):
        raise ConfigError(
            ['expected a mapping with name, scenario, features_window, seeds'], source
        )
    at = doc.pop('__line__', 1)
    problems = []
    for key in doc.keys() - set(KEYS):
        problems.append(f'line {line_of(at, key)}: unknown key {key!r} (known: {", ".join(KEYS)})')
    raw, scenario = _inputs(doc, path, lambda key: line_of(at, key), problems)
    window = _window(
        doc.get('features_window'), scenario, line_of(at, 'features_window'), problems
    )
    seeds = _seeds(doc.get('seeds'), line_of(at, 'seeds'), problems)
    grid = _grid(doc.get('grid', {}), raw, line_of, line_of(at, 'grid'), problems)
    scatter = _scatter(
        doc.get('scatter', {}),
        raw,
        {k for k, _ in grid},
        line_of,
        line_of(at, 'scatter'),
        problems,
    )
    bags = doc.get('bags', True)
    if not isinstance(bags, bool):
        problems.append(f'line {line_of(at, "bags")}: bags: got {bags!r}, expected true or false')
    compression = doc.get('bag_compression', 'zstd')
    if compression not in COMPRESSIONS:
        problems.append(
            f'line {line_of(at, "bag_compression")}: bag_compression: got {compression!r}, '
            f'expected one of {", ".join(COMPRESSIONS)}'
        )
    level = _zstd_level(doc.get('bag_zstd_level'), line_of(at, 'bag_zstd_level'), problems)
    if not isinstance(doc.get('name'), str) or not doc.get('name'):
        problems.append(f'line {line_of(at, "name")}: name: expected a non-empty string')
    count = math.prod(len(v) for _, v in grid) * len(seeds)
    if count > MAX_RUNS:
        problems.append(
            f'line {line_of(at, "grid")}: the grid has {count} runs, more than {MAX_RUNS}'
        )
    if problems:
        raise ConfigError(problems, source)
    return SweepSpec(
        doc['name'], raw, scenario, window, seeds, grid, scatter, bags, source, compression, level
    )


def _zstd_level(level, line: int, problems: list) -> int | None:
    """``bag_zstd_level`` as an int, None when absent; a problem if it is not a level."""
    lo, hi = ZSTD_LEVELS
    if level is None:
        return None
    if isinstance(level, bool) or not isinstance(level, int) or not lo <= level <= hi:
        problems.append(
            f'line {line}: bag_zstd_level: got {level!r}, expected an integer in [{lo}, {hi}]'
        )
        return None
    return level


def _inputs(doc: dict, path: Path, line_of, problems: list) -> tuple[dict, Scenario]:
    """The base compressor mapping (validated) and the scenario, with the duration override."""
    base, line = doc.get('base', 'default'), line_of('base')
    raw = {}
    try:
        raw, _, dup = params.load_raw(None if base == 'default' else path.parent / str(base))
        params.from_mapping(raw, str(base))
        problems += [f'base: {p}' for p in dup]
    except ConfigError as exc:
        problems += [f'line {line}: base {base!r}: {p}' for p in exc.problems]
    name, line = str(doc.get('scenario', '')), line_of('scenario')
    file = (
        path.parent / name if name.endswith(('.yaml', '.yml')) else SCENARIO_DIR / f'{name}.yaml'
    )
    try:
        scenario = load_scenario(file, raw or None)
    except ConfigError as exc:
        problems += [f'line {line}: scenario {name!r}: {p}' for p in exc.problems]
        return raw, Scenario(name, '', math.nan, (), str(file))
    if 'duration' in doc:
        duration = number(
            doc['duration'], 'duration', line_of('duration'), problems, lo=1e-3, hi=1e6
        )
        scenario = dataclasses.replace(scenario, duration=duration)
    return raw, scenario


def _window(value, scenario: Scenario, line: int, problems: list) -> tuple[float, float]:
    if not (isinstance(value, list) and len(value) == 2):
        problems.append(
            f'line {line}: features_window: expected [start, end] in seconds, got {value!r}'
        )
        return math.nan, math.nan
    hi = scenario.duration if math.isfinite(scenario.duration) else 1e6
    start, end = (number(v, 'features_window', line, problems, lo=0.0, hi=hi) for v in value)
    if start >= end:
        problems.append(
            f'line {line}: features_window: start {start:g} s must be before end {end:g} s'
        )
    return start, end


def _seeds(value, line: int, problems: list) -> tuple[int, ...]:
    ok = (
        isinstance(value, list)
        and value
        and all(
            isinstance(s, int) and not isinstance(s, bool) and 0 <= s <= MAX_SEED for s in value
        )
    )
    if not ok or len(set(value)) != len(value):
        problems.append(
            f'line {line}: seeds: expected a non-empty list of distinct integers in '
            f'[0, {MAX_SEED}], got {value!r}'
        )
        return ()
    return tuple(value)


def _grid(value, raw: dict, line_of, line: int, problems: list) -> tuple[tuple[str, tuple], ...]:
    if not isinstance(value, dict):
        problems.append(f'line {line}: grid: expected a mapping of keys to lists of values')
        return ()
    at = value.pop('__line__', line)
    out = []
    for key, values in value.items():
        line = line_of(at, key)
        if not (isinstance(values, list) and values):
            problems.append(f'line {line}: grid.{key}: expected a non-empty list of values')
            continue
        values = [strip_lines(v) for v in values]
        _grid_problems(key, values, raw, line, problems)
        out.append((str(key), tuple(values)))
    return tuple(out)


def _grid_problems(key: str, values: list, raw: dict, line: int, problems: list) -> None:
    """Faults: lists of mappings (their content fails per run); other keys: checked on the base."""
    if key == 'faults':
        for v in values:
            if not (isinstance(v, list) and all(isinstance(f, dict) for f in v)):
                problems.append(
                    f'line {line}: grid.faults: expected lists of fault mappings, got {v!r}'
                )
        return
    if key == LINE_KEY or key.startswith('faults'):
        problems.append(
            f'line {line}: grid.{key}: vary it through the grid key '
            f'{"line_frequency" if key == LINE_KEY else "faults"}, which labels the runs'
        )
        return
    if key == 'line_frequency':
        for v in values:
            number(v, 'grid.line_frequency', line, problems, *LINE_RANGE)
        return
    for v in values:
        try:
            apply_changes(raw, {key: v}, f'line {line}')
        except ConfigError as exc:
            problems += [f'line {line}: grid.{key} = {v!r}: {p}' for p in exc.problems]


def _scatter(value, raw: dict, grid_keys: set, line_of, line: int, problems: list) -> tuple:
    if not isinstance(value, dict):
        problems.append(
            f'line {line}: scatter: expected a mapping of dotted keys to relative sigmas'
        )
        return ()
    at = value.pop('__line__', line)
    out = []
    for key, sigma in value.items():
        line = line_of(at, key)
        sigma = number(sigma, f'scatter.{key}', line, problems, lo=0.0, hi=MAX_SIGMA)
        leaves = _leaves(raw, str(key))
        if not leaves:
            problems.append(
                f'line {line}: scatter.{key}: no numeric parameter of the base compressor'
            )
        if key in grid_keys or {k for k, _ in leaves} & grid_keys:
            problems.append(f'line {line}: scatter.{key}: also a grid key; vary it in one place')
        out += [(k, sigma, v) for k, v in leaves]
    return tuple(out)


def _leaves(raw, key: str) -> list[tuple[str, float]]:
    """(concrete dotted key, number) under ``key``; a list section without ``[i]`` fans out."""
    nodes = [('', raw)]
    for token in key.split('.'):
        m = PATH_TOKEN.fullmatch(token)
        if not m:
            return []
        name, index = m.group(1), m.group(2)
        nodes = [
            (f'{p}.{name}'.lstrip('.'), n[name])
            for p, n in nodes
            if isinstance(n, dict) and name in n
        ]
        nodes = [leaf for p, n in nodes for leaf in _index(p, n, index)]
    return [
        (p, float(n))
        for p, n in nodes
        if isinstance(n, (int, float)) and not isinstance(n, bool) and math.isfinite(n)
    ]


def _index(path: str, node, index: str | None) -> list[tuple[str, Any]]:
    """``node[index]``; without an index, every entry of a list (itself otherwise)."""
    if index is not None:
        ok = isinstance(node, list) and int(index) < len(node)
        return [(f'{path}[{index}]', node[int(index)])] if ok else []
    if isinstance(node, list):
        return [(f'{path}[{i}]', e) for i, e in enumerate(node)]
    return [(path, node)]
