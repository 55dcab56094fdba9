"""ruff with the project's ament-style configuration (ruff.toml) over the whole tree."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _ruff(*args: str) -> subprocess.CompletedProcess:
    ruff = shutil.which('ruff', path=str(Path(sys.executable).parent)) or shutil.which('ruff')
    if ruff is None:
        pytest.fail('ruff is not installed: it is in the [test] extra (pip install -e .[test])')
    return subprocess.run(
        [ruff, *args, str(ROOT)], cwd=ROOT, capture_output=True, text=True, timeout=120
    )


def test_the_tree_passes_ruff_with_the_project_configuration():
    out = _ruff('check', '--output-format', 'concise')
    assert out.returncode == 0, out.stdout + out.stderr


def test_the_tree_is_ruff_formatted():
    """``ruff format`` (99 columns, single quotes) leaves every file as it is."""
    out = _ruff('format', '--check')
    assert out.returncode == 0, out.stdout + out.stderr + '\nrun `ruff format .`'
