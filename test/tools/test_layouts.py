"""The shipped Foxglove and PlotJuggler layouts: every topic and field path
exists in a real bag.
"""

from __future__ import annotations

import importlib.util
import json
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from rosbags.highlevel import AnyReader

from compressor_vib_ros.tools import cli

ROOT = Path(__file__).resolve().parents[2]
FOXGLOVE = ROOT / 'layouts' / 'compressor_vib.foxglove.json'
PLOTJUGGLER = ROOT / 'layouts' / 'compressor_vib.plotjuggler.xml'
_STEP = re.compile(r'\.?([A-Za-z_][A-Za-z0-9_]*)|\[(\d+)(?::(\d+))?\]')


@pytest.fixture(scope='module')
def last_messages(tmp_path_factory):
    """{topic: last message} of a 6 s run with a motor start and a line-frequency step (so
    every topic has messages, spectra from 5.5 s on).
    """
    tmp = tmp_path_factory.mktemp('layouts')
    scenario = tmp / 'bench.yaml'
    scenario.write_text(
        'name: bench\nduration: 6.0\nevents:\n  - {at: 0.0, motor: true}\n'
        '  - {at: 4.0, line_frequency: 50.0}\n'
    )
    bag = tmp / 'bag'
    assert cli.main(['simulate', '--scenario', str(scenario), '--out', str(bag), '--quiet']) == 0
    out = {}
    with AnyReader([bag]) as reader:
        for conn, _, raw in reader.messages():
            out[conn.topic] = reader.deserialize(raw, conn.msgtype)
    return out


def resolve(msg, path: str):
    """The value at a Foxglove message path's field part (``.a.b[0]``, slices ``[i:j]`` with j
    inclusive); AssertionError if a field is missing or an index out of range.
    """
    value, pos = msg, 0
    while pos < len(path):
        m = _STEP.match(path, pos)
        assert m, f'cannot parse {path!r} at {pos}'
        name, index, end = m.groups()
        if name:
            assert hasattr(value, name), f'no field {name!r} in {path!r}'
            value = getattr(value, name)
        else:
            last = int(end) if end is not None else int(index)
            assert last < len(value), f'{path!r}: index {last} outside {len(value)} elements'
            value = value[int(index) : last + 1] if end is not None else value[int(index)]
        pos = m.end()
    return value


def foxglove_paths(node) -> list[str]:
    """Every message path (series values, x-axis paths, state paths) and topic in the layout."""
    out = []
    if isinstance(node, dict):
        for key, value in node.items():
            if key in ('value', 'xValuePath', 'topicToRender') and isinstance(value, str):
                out.append(value)
            else:
                out += foxglove_paths(value)
    elif isinstance(node, list):
        for item in node:
            out += foxglove_paths(item)
    return out


def test_shipped_foxglove_layout_is_the_generator_output():
    spec = importlib.util.spec_from_file_location(
        'make_foxglove_layout', ROOT / 'scripts' / 'make_foxglove_layout.py'
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert FOXGLOVE.read_text(encoding='utf-8') == module.text()


def test_every_foxglove_path_exists_in_a_real_bag(last_messages):
    paths = foxglove_paths(json.loads(FOXGLOVE.read_text(encoding='utf-8')))
    assert len(paths) >= 12
    panels = json.dumps(json.loads(FOXGLOVE.read_text()))
    for kind in ('"Plot"', '"DiagnosticsSummary"', '"DiagnosticsDetail"', '"StateTransitions"'):
        assert kind in panels, kind
    for path in paths:
        topic, _, fields = path.partition('.')
        assert topic in last_messages, (
            f'{path}: no topic {topic} in the bag ({sorted(last_messages)})'
        )
        value = resolve(last_messages[topic], '.' + fields if fields else '')
        if '[' in fields and ':' in fields:  # a spectrum row: one value per bin
            assert len(value) == last_messages[topic].layout.dim[1].size, path


def plotjuggler_value(messages: dict, curve: str):
    """A PlotJuggler curve name resolved: the longest bag topic prefixing it, then its fields
    separated by '/'; JointState fields sit under the joint's name (``.../crankshaft/velocity``).
    """
    topic = max((t for t in messages if curve.startswith(t + '/')), key=len, default=None)
    assert topic, f'{curve}: no topic of the bag prefixes it'
    msg, steps = messages[topic], curve[len(topic) + 1 :].split('/')
    if hasattr(msg, 'name') and isinstance(msg.name, list) and steps[0] in msg.name:  # JointState
        return getattr(msg, steps[1])[msg.name.index(steps[0])]
    return resolve(msg, ''.join(f'.{s}' for s in steps))


def test_every_plotjuggler_curve_exists_in_a_real_bag(last_messages):
    curves = [c.get('name') for c in ET.parse(PLOTJUGGLER).getroot().iter('curve')]
    assert len(curves) >= 10
    for curve in curves:
        value = plotjuggler_value(last_messages, curve)
        assert isinstance(value, (int, float, bool)), (curve, value)


def test_the_resolvers_catch_a_wrong_path(last_messages):
    with pytest.raises(AssertionError):
        resolve(last_messages['/housing/imu'], '.linear_acceleration.w')
    with pytest.raises(AssertionError):
        resolve(last_messages['/housing/spectrum'], '.data[2049:8196]')
    with pytest.raises(AssertionError):
        plotjuggler_value(last_messages, '/shaft/state/wristpin/velocity')
