"""
Session-wide test set-up: the layers' folders, their markers, and this run's own DDS domain.

The tests live by layer: ``core`` (the numpy planner), ``tools`` (CLI, plots, scene files,
the reference solver), ``ros`` (the node in-process, with rclpy) and ``process`` (the installed
executables as processes, colcon). The folder gives the marker (``core``, ``tools``, ``ros``,
``process``); the linters and the layer test at the top carry ``linter``. ``make test-quick``
runs ``-m "core or tools"``.
"""

import os
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
LAYERS = ('core', 'tools', 'ros', 'process')


def pytest_configure(config):
    """Choose a ROS domain for the run (unless set) and limit discovery to localhost."""
    os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 101))
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')


def pytest_collection_modifyitems(config, items):
    """Mark every test with the layer of its folder."""
    for item in items:
        path = Path(str(item.fspath)).resolve()
        for layer in LAYERS:
            if (HERE / layer) in path.parents:
                item.add_marker(getattr(pytest.mark, layer))


@pytest.fixture
def ros_domain_id() -> int:
    """Return the ROS domain id of this test run (also in the environment as ROS_DOMAIN_ID)."""
    return int(os.environ['ROS_DOMAIN_ID'])
