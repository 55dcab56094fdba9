"""``compressor-vib repair`` on the bag of a SIGKILLed node (issue 12, item 9)."""

from __future__ import annotations

import shutil
import struct
from pathlib import Path

import pytest
import yaml
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Message
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from compressor_vib_ros.tools import cli


def streamed(path: Path) -> list[tuple[str, int, bytes]]:
    """(channel id, log time, data) of every message a streaming reader gets from a (torn) file."""
    out = []
    with path.open('rb') as f:
        try:
            for record in StreamReader(f, validate_crcs=True).records:
                if isinstance(record, Message):
                    out.append((record.channel_id, record.log_time, record.data))
        except (McapError, EOFError, ValueError, struct.error):  # the torn end
            pass
    return out


@pytest.fixture
def killed(killed_node_bag, tmp_path) -> Path:
    """A private copy of the killed node's bag directory."""
    return Path(shutil.copytree(killed_node_bag, tmp_path / killed_node_bag.name))


def test_the_killed_file_has_no_summary(killed):
    (file,) = killed.glob('*.mcap')
    with file.open('rb') as f, pytest.raises(McapError):
        make_reader(f).get_summary()
    assert not (killed / 'metadata.yaml').exists()  # the node writes it when a file is finished


def _cut_inside_the_last_chunk(file: Path) -> None:
    """Tear the file 1 kB into its last chunk, as a kill during a chunk write would."""
    data = file.read_bytes()
    last_chunk = data.rfind(
        b'\x06', 0, len(data) - 2048
    )  # a byte 0x06 (Chunk opcode) well before the end
    assert last_chunk > 0
    file.write_bytes(data[: max(last_chunk + 1024, len(data) - 4096)])


@pytest.mark.parametrize('torn', [False, True], ids=['as killed', 'torn inside a chunk'])
def test_repair_keeps_every_complete_chunk_and_finishes_the_file(killed, torn, capsys):
    (file,) = killed.glob('*.mcap')
    if torn:
        _cut_inside_the_last_chunk(file)
    original = file.read_bytes()
    expected = streamed(file)
    assert len(expected) > 5000
    assert cli.main(['repair', str(killed), '--json']) == 0
    report = yaml.safe_load(capsys.readouterr().out)
    (entry,) = report['files']
    assert entry['repaired'] and entry['messages'] == len(expected)
    assert (killed / f'{file.name}.truncated').read_bytes() == original  # nothing is lost
    # the official readers open the result: indexed reader with summary, rosbags, mcap-ros2-support
    with file.open('rb') as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        assert summary.statistics.message_count == len(expected)
        topics = {c.id: c.topic for c in summary.channels.values()}
        got = [(m.log_time, m.data) for _, _, m in reader.iter_messages(log_time_order=False)]
    assert got == [(t, d) for _, t, d in expected]  # same messages, same order, same bytes
    with file.open('rb') as f:
        decoded = sum(
            1 for _ in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages()
        )
    assert decoded == len(expected)
    with AnyReader([killed]) as bag:  # reads metadata.yaml
        assert bag.message_count == len(expected)
        counts = {c.topic: c.msgcount for c in bag.connections}
        assert sum(1 for _ in bag.messages()) == len(expected)
    per_topic = {}
    for cid, _, _ in expected:
        per_topic[topics[cid]] = per_topic.get(topics[cid], 0) + 1
    assert {t: n for t, n in counts.items() if n} == per_topic
    info = yaml.safe_load((killed / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['starting_time']['nanoseconds_since_epoch'] == expected[0][1]
    assert info['duration']['nanoseconds'] == expected[-1][1] - expected[0][1]
    assert info['relative_file_paths'] == [file.name]
    with file.open('rb') as f:  # the rosbag2 record inside agrees with metadata.yaml
        (record,) = [r for r in make_reader(f).iter_metadata() if r.name == 'rosbag2']
    inside = yaml.safe_load(record.metadata['serialized_metadata'])
    assert inside['message_count'] == info['message_count'] == len(expected)


def test_repair_leaves_a_finished_file_alone(offline_bag, tmp_path, capsys):
    bag = Path(shutil.copytree(offline_bag, tmp_path / 'bag'))
    (file,) = bag.glob('*.mcap')
    before = file.read_bytes()
    assert cli.main(['repair', str(file)]) == 0
    assert 'already finished' in capsys.readouterr().out
    assert file.read_bytes() == before and not list(bag.glob('*.truncated'))


def test_repair_refuses_what_is_not_an_mcap_file(tmp_path, capsys):
    junk = tmp_path / 'junk.mcap'
    junk.write_bytes(b'not an mcap file at all')
    assert cli.main(['repair', str(junk)]) == 1
    assert 'not an MCAP file' in capsys.readouterr().err
    assert junk.read_bytes() == b'not an mcap file at all'
    assert cli.main(['repair', str(tmp_path / 'missing.mcap')]) == 1
    assert 'missing.mcap does not exist' in capsys.readouterr().err
