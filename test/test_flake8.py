"""Run ament_flake8 over the package, the tests and every other Python file of the repository."""

from pathlib import Path

from ament_flake8.main import main_with_errors
import pytest

REPO = Path(__file__).resolve().parents[1]

# Output of a colcon build made inside the repository. ament_flake8 already skips folders
# whose names start with '.' or '_' (so .venv and __pycache__) and those holding AMENT_IGNORE.
NOT_SOURCE = ('build', 'install', 'log', 'out')


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8(monkeypatch):
    """Every Python file follows the ROS 2 style (ament_flake8's configuration)."""
    monkeypatch.chdir(REPO)
    excludes = [str(REPO / name) for name in NOT_SOURCE]
    rc, errors = main_with_errors(argv=['--exclude', *excludes])
    assert rc == 0, \
        'Found %d code style errors / warnings:\n' % len(errors) + \
        '\n'.join(errors)
