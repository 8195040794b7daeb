"""Run ament_pep257 over the package and the tests."""

from pathlib import Path

from ament_pep257.main import main
import pytest

REPO = Path(__file__).resolve().parents[1]

# Output of a colcon build made inside the repository. ament_pep257 already skips folders
# whose names start with '.' or '_' (so .venv and __pycache__).
NOT_SOURCE = ('build', 'install', 'log', 'out')


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257(monkeypatch):
    """Every docstring follows PEP 257 as ROS 2 checks it (the 'ament' convention)."""
    monkeypatch.chdir(REPO)
    excludes = [str(REPO / name) for name in NOT_SOURCE]
    rc = main(argv=['.', 'test', '--exclude', *excludes])
    assert rc == 0, 'Found code style errors / warnings'
