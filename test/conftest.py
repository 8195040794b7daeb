"""Session-wide test set-up: keep this run's DDS traffic on this machine and in its own domain."""

import os

import pytest


def pytest_configure(config):
    """Choose a ROS domain for the run (unless set) and limit discovery to localhost."""
    os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 101))
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')


@pytest.fixture
def ros_domain_id() -> int:
    """Return the ROS domain id of this test run (also in the environment as ROS_DOMAIN_ID)."""
    return int(os.environ['ROS_DOMAIN_ID'])
