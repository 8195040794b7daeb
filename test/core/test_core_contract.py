"""
The success contract's check of apf_dwa_planner.core.planner (``_broken_contract``).

The raw and the optimized path are checked as one array of points; each table row breaks one
clause in one of the two paths and names what the message must say, so that the joined
arrays' indices map back to the right path and point.
"""

from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.core.geometry import as_obstacles
from apf_dwa_planner.core.obstacles import DiscField
from apf_dwa_planner.core.planner import _broken_contract
import numpy as np
import pytest

CONFIG = PlannerConfig(world_bounds=(0.0, 0.0, 10.0, 10.0))
START = np.array([1.0, 5.0])
GOAL = np.array([9.0, 5.0])
CIRCLES = as_obstacles([(5.0, 7.0, 1.0)])          # its surface 1 m above the straight line
RAW = np.array([[1.0, 5.0], [3.0, 5.0], [5.0, 5.0], [7.0, 5.0], [9.0, 5.0]])
SHORT = np.array([[1.0, 5.0], [5.0, 5.0], [9.0, 5.0]])


def check(raw, short, circles=CIRCLES):
    """Run the contract's check of ``raw`` and ``short`` among ``circles``."""
    return _broken_contract(raw, short, START, GOAL, DiscField(circles, 1.0, 1.0), CONFIG)


def moved(path, k, point):
    """Return ``path`` with point ``k`` moved to ``point``."""
    out = path.copy()
    out[k] = point
    return out


def test_valid_paths_pass():
    assert check(RAW, SHORT) is None
    assert check(RAW, SHORT, as_obstacles([])) is None


def test_the_goal_may_lie_on_the_margin():
    on_goal = as_obstacles([(9.0, 5.0 + 1.0 + CONFIG.safety_margin, 1.0)])
    assert check(RAW, SHORT, on_goal) is None


@pytest.mark.parametrize('raw, short, words', [
    (RAW[1:], SHORT, 'the raw path runs from (3.000, 5.000)'),
    (RAW, SHORT[:-1], 'the optimized path runs from (1.000, 5.000) to (5.000, 5.000)'),
    (moved(RAW, 2, (5.0, 10.5)), SHORT, 'point 2 of the raw path (5.000, 10.500) lies outside'),
    (RAW, moved(SHORT, 1, (-0.5, 5.0)), 'point 1 of the optimized path (-0.500, 5.000) lies'),
    (moved(RAW, 3, (5.0, 5.9)), SHORT, 'point 3 of the raw path (5.000, 5.900) is 0.100000 m'),
    (RAW, moved(SHORT, 1, (5.0, 5.85)), 'point 1 of the optimized path (5.000, 5.850) is 0.150'),
])
def test_each_broken_clause_is_named(raw, short, words):
    message = check(raw, short)
    assert message is not None and words in message, message


def test_segments_that_cross_a_circle_are_named_by_path_and_index():
    # Ends that keep the margin, a segment between them through the circle's rectangle test.
    circles = as_obstacles([(5.0, 5.0, 0.5)])
    raw = np.array([[1.0, 5.0], [3.0, 5.0], [3.0, 6.0], [7.0, 6.0], [7.0, 5.0], [9.0, 5.0]])
    short = np.array([[1.0, 5.0], [3.0, 4.0], [7.0, 5.6], [9.0, 5.0]])
    assert check(raw, raw, circles) is None
    message = check(raw, short, circles)
    assert message is not None
    assert 'segment 1 of the optimized path, (3.000, 4.000) to (7.000, 5.600)' in message
    message = check(short, raw, circles)
    assert message is not None and 'segment 1 of the raw path' in message
