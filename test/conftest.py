"""Shared fixtures: the default compressor and small builders for analytic test cases."""
import dataclasses as dc
import os
import random
import subprocess
import sys
import time
from pathlib import Path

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


# --- bags for the bag/, tools/ and ros/ tests ---------------------------------------------------

ROOT = Path(__file__).resolve().parents[1]


def _wait(predicate, timeout: float, what: str):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if (value := predicate()):
            return value
        time.sleep(0.05)
    raise AssertionError(f'timed out after {timeout:g} s waiting for {what}')


@pytest.fixture(scope='session')
def offline_bag(tmp_path_factory) -> Path:
    """A 3 s bag directory of the paper scenario from ``compressor-vib simulate`` (default start: now)."""
    from compressor_vib_ros.tools import cli
    out = tmp_path_factory.mktemp('offline') / 'paper'
    assert cli.main(['simulate', '--scenario', 'paper', '--duration', '3', '--out', str(out), '--quiet']) == 0
    return out


@pytest.fixture(scope='session')
def killed_node_bag(tmp_path_factory) -> Path:
    """The bag directory of a console node SIGKILLed after about 4 s of logging (flush 0.5 s),
    on a random ROS domain; the file ends without summary, as the kill left it."""
    bags = tmp_path_factory.mktemp('killed')
    domain = random.SystemRandom().randint(101, 200)     # test_node.py draws from 1..100
    env = os.environ | {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST', 'ROS_DOMAIN_ID': str(domain),
                        'PYTHONPATH': os.pathsep.join(filter(None, [str(ROOT), os.environ.get('PYTHONPATH')]))}
    proc = subprocess.Popen([sys.executable, '-m', 'compressor_vib_ros.ros.node', '--ros-args', '--params-file',
                             str(ROOT / 'config/node.yaml'), '-p', f'bag.path:={bags}', '-p', 'status_period:=0.0',
                             '-p', 'bag.flush_period:=0.5'], cwd=ROOT, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        file = _wait(lambda: next(bags.glob('*/*.mcap'), None) or proc.poll() is not None, 120.0, 'the bag file')
        assert proc.poll() is None, proc.communicate()
        start = file.stat().st_size
        _wait(lambda: file.stat().st_size > start + 200_000, 60.0, 'a few flushed chunks')
        time.sleep(1.0)
    finally:
        proc.kill()
        proc.communicate(timeout=30)
    return file.parent
