"""The layers of ../shared/LAYERS.md, as the import-linter contracts in setup.cfg state them."""

import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LINT = [
    sys.executable,
    '-c',
    'import sys; from importlinter.cli import lint_imports_command as c; sys.exit(c())',
]


def lint(package_parent: Path) -> subprocess.CompletedProcess:
    """lint-imports with the project's contracts over the package found in ``package_parent``."""
    return subprocess.run(
        [*LINT, str(ROOT / 'setup.cfg')],
        cwd=package_parent,
        capture_output=True,
        text=True,
        env={'PYTHONPATH': str(package_parent), 'PATH': '/usr/bin:/bin'},
        timeout=300,
    )


def test_the_package_keeps_every_layer_contract():
    out = lint(ROOT)
    assert out.returncode == 0, out.stdout + out.stderr
    assert 'Contracts: 4 kept, 0 broken.' in out.stdout, out.stdout


def test_a_ros_import_in_the_physics_core_breaks_the_contracts(tmp_path):
    """The contracts can fail: the same package with ``import rclpy`` in model/ is refused."""
    shutil.copytree(
        ROOT / 'compressor_vib_ros',
        tmp_path / 'compressor_vib_ros',
        ignore=shutil.ignore_patterns('__pycache__'),
    )
    line = tmp_path / 'compressor_vib_ros' / 'model' / 'line.py'
    line.write_text(line.read_text() + '\nimport rclpy  # noqa\n')
    out = lint(tmp_path)
    assert out.returncode != 0
    assert (
        'model/ and runtime/ import no ROS or MCAP package, not even indirectly BROKEN'
        in out.stdout
    ), out.stdout
    assert 'compressor_vib_ros.model.line -> rclpy' in out.stdout, out.stdout
