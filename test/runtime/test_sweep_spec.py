"""runtime.sweep_spec: validation by key and line, the grid, scatter draws and run ids."""

from __future__ import annotations

import pytest

from compressor_vib_ros.model.schema import ConfigError
from compressor_vib_ros.runtime.sweep_spec import load_sweep, scatter_values

GOOD = """\
name: study
scenario: paper
duration: 3.0
features_window: [1.0, 3.0]
seeds: [1, 2, 3]
grid:
  faults:
    - []
    - [{kind: unbalance, counterweight_error: -0.3}]
  line_frequency: [50.0, 60.0]
  'kit.mass': [5.5, 6.0]
scatter:
  springs.axial_stiffness: 0.05
  'feet[1].axial_stiffness': 0.1
bags: false
"""


def _load(tmp_path, text):
    path = tmp_path / 'spec.yaml'
    path.write_text(text)
    return load_sweep(path)


def test_full_factorial_with_seeds_innermost(tmp_path):
    spec = _load(tmp_path, GOOD)
    runs = spec.runs()
    assert len(runs) == 2 * 2 * 2 * 3 and len({r.run_id for r in runs}) == len(runs)
    assert [r.seed for r in runs[:4]] == [1, 2, 3, 1]
    first = runs[0]
    assert first.labels['faults'] == '[]' and first.labels['line_frequency'] == 50.0
    assert first.labels['kit.mass'] == 5.5 and first.changes['simulation.line_frequency'] == 50.0
    assert runs[-1].labels['faults'] == '[{"counterweight_error":-0.3,"kind":"unbalance"}]'
    assert spec.scenario.duration == 3.0 and spec.window == (1.0, 3.0)
    assert [r.run_id for r in _load(tmp_path, GOOD).runs()] == [r.run_id for r in runs]  # stable


def test_scatter_fans_out_over_a_list_section_and_pairs_units_by_seed(tmp_path):
    spec = _load(tmp_path, GOOD)
    keys = [k for k, _, _ in spec.scatter]
    assert keys == [f'springs[{i}].axial_stiffness' for i in range(4)] + [
        'feet[1].axial_stiffness'
    ]
    runs = spec.runs()
    by_seed = {}
    for r in runs:
        by_seed.setdefault(r.seed, set()).add(tuple(r.labels[k] for k in keys))
    assert all(
        len(units) == 1 for units in by_seed.values()
    )  # one unit per seed, in every grid point
    assert len({next(iter(u)) for u in by_seed.values()}) == 3
    draws = scatter_values(spec.scatter, 7)
    assert draws == scatter_values(spec.scatter[:1], 7) | scatter_values(
        spec.scatter[1:], 7
    )  # independent keys
    spread = [
        scatter_values(spec.scatter[:1], s)['springs[0].axial_stiffness'] / spec.scatter[0][2] - 1
        for s in range(2000)
    ]
    assert abs(sum(spread) / len(spread)) < 0.005
    assert (sum(x * x for x in spread) / len(spread)) ** 0.5 == pytest.approx(0.05, rel=0.05)


def test_a_changed_input_changes_every_run_id(tmp_path):
    a = _load(tmp_path, GOOD).runs()
    b = _load(tmp_path, GOOD.replace('duration: 3.0', 'duration: 3.5')).runs()
    assert not {r.run_id for r in a} & {r.run_id for r in b}


@pytest.mark.parametrize(
    'edit, message',
    [
        (('bags: false', 'bags: maybe'), "line 15: bags: got 'maybe'"),
        (('seeds: [1, 2, 3]', 'seeds: [1, -2]'), 'line 5: seeds: expected a non-empty list'),
        (
            ('features_window: [1.0, 3.0]', 'features_window: [2.0, 1.0]'),
            'start 2 s must be before end 1 s',
        ),
        (
            ('features_window: [1.0, 3.0]', 'features_window: [1.0, 9.0]'),
            'features_window: got 9.0',
        ),
        (('scenario: paper', 'scenario: nope'), "scenario 'nope'"),
        (("'kit.mass': [5.5, 6.0]", "'kit.mass': [5.5, -1.0]"), 'line 11: grid.kit.mass = -1.0'),
        (("'kit.mass': [5.5, 6.0]", "'kit.nothing': [1.0]"), 'line 11: grid.kit.nothing = 1.0'),
        (
            ('line_frequency: [50.0, 60.0]', 'line_frequency: [0.0]'),
            'grid.line_frequency: got 0.0',
        ),
        (
            ('line_frequency: [50.0, 60.0]', 'line_frequency: []'),
            'grid.line_frequency: expected a non-empty list',
        ),
        (
            ('    - []\n', '    - {kind: spring}\n'),
            'grid.faults: expected lists of fault mappings',
        ),
        (
            ('springs.axial_stiffness: 0.05', 'springs.axial_stifness: 0.05'),
            'line 13: scatter.springs.axial_stifness: no numeric parameter',
        ),
        (
            ('springs.axial_stiffness: 0.05', 'springs.axial_stiffness: 0.9'),
            'expected a number in [0, 0.5]',
        ),
        (('springs.axial_stiffness: 0.05', 'kit.mass: 0.05'), 'scatter.kit.mass: also a grid key'),
        (('name: study', 'nam: study'), "line 1: unknown key 'nam'"),
        (
            ("'kit.mass'", "'simulation.line_frequency'"),
            'vary it through the grid key line_frequency',
        ),
        (('bags: false', 'bag_compression: gzip'), "line 15: bag_compression: got 'gzip'"),
        (('bags: false', 'bag_zstd_level: 23'), 'line 15: bag_zstd_level: got 23'),
        (('bags: false', 'bag_zstd_level: 1.5'), 'line 15: bag_zstd_level: got 1.5'),
        (('bags: false', 'bag_zstd_level: true'), 'line 15: bag_zstd_level: got True'),
        (('duration: 3.0', 'duration: 0'), 'line 3: duration: got 0'),
    ],
)
def test_every_problem_names_its_line_and_key(tmp_path, edit, message):
    with pytest.raises(ConfigError) as err:
        _load(tmp_path, GOOD.replace(*edit))
    assert message in str(err.value)


def test_all_problems_at_once_and_hostile_files(tmp_path):
    with pytest.raises(ConfigError) as err:
        _load(
            tmp_path,
            GOOD.replace('bags: false', 'bags: 3').replace('seeds: [1, 2, 3]', 'seeds: []'),
        )
    assert 'bags' in str(err.value) and 'seeds' in str(err.value)
    with pytest.raises(ConfigError, match='duplicate'):
        _load(tmp_path, GOOD + 'bags: true\n')
    with pytest.raises(ConfigError, match='expected a mapping'):
        _load(tmp_path, '- 1\n- 2\n')
    with pytest.raises(ConfigError, match='alias'):
        _load(tmp_path, 'a: &a [' + ', '.join(['*a'] * 5) + ']\n')


def test_the_zstd_level_is_the_writers_unless_set_and_part_of_the_run_id(tmp_path):
    default = _load(tmp_path, GOOD)
    assert default.bag_zstd_level is None
    level = _load(tmp_path, GOOD.replace('bags: false', 'bags: true\nbag_zstd_level: -7'))
    assert level.bag_zstd_level == -7
    bags = _load(tmp_path, GOOD.replace('bags: false', 'bags: true'))
    assert {r.run_id for r in level.runs()}.isdisjoint(r.run_id for r in bags.runs())
