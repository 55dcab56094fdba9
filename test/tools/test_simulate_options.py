"""``compressor-vib simulate``: --start-time, --overwrite, the output errors, tqdm
progress (issue 12).
"""

from __future__ import annotations

import fcntl
import os
import pty
import struct
import subprocess
import termios
import time
from datetime import datetime, timezone

import pytest
import yaml
from helpers import cli_command
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader

from compressor_vib_ros.tools import cli

SHORT = ['simulate', '--scenario', 'paper', '--duration', '0.5', '--quiet']


def _stamps_and_log_times(bag):
    out = []
    with AnyReader([bag]) as reader:
        for conn, t, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            header = getattr(msg, 'header', None)
            out.append(
                (
                    conn.topic,
                    t,
                    None if header is None else header.stamp.sec * 10**9 + header.stamp.nanosec,
                )
            )
    return out


@pytest.mark.parametrize(
    'start, expected_ns',
    [
        ('0', 0),
        (
            '2026-12-16T17:00:00Z',
            int(datetime(2026, 12, 16, 17, tzinfo=timezone.utc).timestamp()) * 10**9,
        ),
        (
            '2026-12-16T18:00:00.25+01:00',
            int(datetime(2026, 12, 16, 17, tzinfo=timezone.utc).timestamp()) * 10**9 + 250_000_000,
        ),
        (
            '2026-12-16T17:00:00',
            int(datetime(2026, 12, 16, 17, tzinfo=timezone.utc).timestamp()) * 10**9,
        ),  # UTC
    ],
)
def test_start_time_sets_stamps_log_times_and_metadata_alike(tmp_path, start, expected_ns):
    bag = tmp_path / 'run'
    assert cli.main([*SHORT, '--out', str(bag), '--start-time', start]) == 0
    rows = _stamps_and_log_times(bag)
    assert min(t for _, t, _ in rows) == expected_ns
    assert all(stamp == t for _, t, stamp in rows if stamp is not None)  # stamp = log time
    motor = [t for topic, t, _ in rows if topic == '/motor/enable']
    assert motor == [expected_ns]  # the paper's t = 0 event
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['starting_time']['nanoseconds_since_epoch'] == expected_ns
    assert info['files'][0]['starting_time']['nanoseconds_since_epoch'] == expected_ns
    assert info['duration']['nanoseconds'] == 500_000_000


def test_default_start_is_now(tmp_path):
    bag = tmp_path / 'now.mcap'
    before = time.time_ns()
    assert cli.main([*SHORT, '--out', str(bag)]) == 0
    with bag.open('rb') as f:
        start = make_reader(f).get_summary().statistics.message_start_time
    assert before <= start <= time.time_ns()


@pytest.mark.parametrize('text', ['yesterday', '1969-12-31T23:59:59Z', '2026-13-01'])
def test_bad_start_time_is_refused_before_anything_is_written(tmp_path, capsys, text):
    assert cli.main([*SHORT, '--out', str(tmp_path / 'x.mcap'), '--start-time', text]) == 2
    err = capsys.readouterr().err
    assert '--start-time' in err and repr(text) in err and 'Traceback' not in err
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize('name', ['run.mcap', 'bagdir'])
def test_existing_output_is_refused_by_name_unless_overwrite(tmp_path, capsys, name):
    out = tmp_path / name
    assert cli.main([*SHORT, '--out', str(out), '--start-time', '0']) == 0
    before = {p: p.stat().st_mtime_ns for p in [out, *out.glob('*')]}
    assert cli.main([*SHORT, '--out', str(out)]) == 1
    err = capsys.readouterr().err
    assert err.strip() == f'error: {out} exists; pass --overwrite to replace it'
    assert {p: p.stat().st_mtime_ns for p in [out, *out.glob('*')]} == before  # untouched
    assert (
        cli.main(
            [*SHORT, '--out', str(out), '--overwrite', '--start-time', '2026-01-01T00:00:00Z']
        )
        == 0
    )
    file = out if out.is_file() else next(out.glob('*.mcap'))
    with file.open('rb') as f:
        assert make_reader(f).get_summary().statistics.message_start_time == 1767225600 * 10**9


def test_overwrite_never_removes_a_directory_that_is_not_a_bag(tmp_path, capsys):
    out = tmp_path / 'notes'
    out.mkdir()
    (out / 'thesis.tex').write_text('precious')
    assert cli.main([*SHORT, '--out', str(out), '--overwrite']) == 1
    assert 'is not a bag directory (it holds thesis.tex)' in capsys.readouterr().err
    assert (out / 'thesis.tex').read_text() == 'precious'


def test_an_output_below_a_file_names_the_bag_and_the_file_in_the_way(tmp_path, capsys):
    (tmp_path / 'plain').write_text('x')
    out = tmp_path / 'plain' / 'run.mcap'
    assert cli.main([*SHORT, '--out', str(out)]) == 1
    err = capsys.readouterr().err
    assert f'cannot create bag file {out}' in err and str(tmp_path / 'plain') in err


def _simulate_process(stderr, *extra):
    return subprocess.run(
        cli_command(
            'simulate',
            '--scenario',
            'paper',
            '--duration',
            '2',
            '--start-time',
            '0',
            '--overwrite',
            *extra,
        ),
        stdout=subprocess.PIPE,
        stderr=stderr,
        timeout=300,
    )


def test_progress_is_quiet_when_stderr_is_a_log_file(tmp_path):
    done = _simulate_process(subprocess.PIPE, '--out', str(tmp_path / 'log.mcap'))
    assert done.returncode == 0, done.stderr
    assert done.stderr == b''  # no bar, no carriage returns in a log


def test_progress_bar_on_a_terminal_and_not_under_quiet(tmp_path):
    for extra, expect_bar in (((), True), (('--quiet',), False)):
        leader, follower = pty.openpty()
        fcntl.ioctl(
            follower, termios.TIOCSWINSZ, struct.pack('HHHH', 24, 100, 0, 0)
        )  # a 100-column terminal
        try:
            done = _simulate_process(follower, '--out', str(tmp_path / 'tty.mcap'), *extra)
            os.close(follower)
            follower = None
            chunks = []
            while True:
                try:
                    chunk = os.read(leader, 65536)
                except OSError:  # EIO: the terminal's other end is closed
                    break
                if not chunk:
                    break
                chunks.append(chunk)
        finally:
            os.close(leader)
            if follower is not None:
                os.close(follower)
        assert done.returncode == 0
        text = b''.join(chunks).decode(errors='replace')
        assert (
            'simulating' in text and '100.0%' in text and '2.00/2.00 s' in text
        ) == expect_bar, text
