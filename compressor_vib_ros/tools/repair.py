"""``compressor-vib repair FILE.mcap|DIR``: finish bags a hard kill cut short
(:mod:`..bag.repair`).

A file is rewritten in place up to its last complete chunk, with summary and rosbag2 metadata
(the original kept as ``FILE.mcap.truncated``); a finished file is left alone. When the file is
part of a rosbag2 bag directory (``DIR/DIR_<i>.mcap`` or a ``metadata.yaml`` beside it), that
directory's ``metadata.yaml`` is rewritten from its files. A directory repairs every file in it.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ..bag.repair import RepairResult, repair_file, update_bag_directory


def _is_bag_directory(file: Path) -> bool:
    parent = file.parent
    return (parent / 'metadata.yaml').exists() or file.stem.rsplit('_', 1)[0] == parent.name


def repair_command(args: argparse.Namespace) -> dict:
    """Repair ``args.path`` (a file or a bag directory); a JSON-ready summary of each file."""
    path = Path(args.path)
    if path.is_dir():
        files = sorted(path.glob('*.mcap'))
        if not files:
            raise ValueError(f'{path}: no .mcap files in this directory')
    elif path.exists():
        files = [path]
    else:
        raise FileNotFoundError(f'{path} does not exist')
    results: list[RepairResult] = [repair_file(f) for f in files]
    metadata = None
    if path.is_dir() or _is_bag_directory(path):
        metadata = str(update_bag_directory(files[0].parent))
    return {
        'files': [
            {
                'path': str(r.path),
                'repaired': r.repaired,
                'messages': r.messages,
                'duration_s': (r.end_ns - r.start_ns) * 1e-9,
                'dropped_bytes': r.dropped_bytes,
                'original': str(r.backup) if r.backup else None,
            }
            for r in results
        ],
        'metadata_yaml': metadata,
    }


def describe(report: dict) -> str:
    """One line per file, and the metadata.yaml written."""
    lines = []
    for f in report['files']:
        if f['repaired']:
            lines.append(
                f'{f["path"]}: repaired, {f["messages"]} messages over '
                f'{f["duration_s"]:.3f} s kept, '
                f'{f["dropped_bytes"]} torn bytes dropped (original kept as {f["original"]})'
            )
        else:
            lines.append(
                f'{f["path"]}: already finished ({f["messages"]} messages), left as it is'
            )
    if report['metadata_yaml']:
        lines.append(f"{report['metadata_yaml']}: rewritten from the bag's files")
    return '\n'.join(lines)
