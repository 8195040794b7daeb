"""
Robustness of the running planner node against bad and heavy obstacle markers (issue 5).

In process: bad markers (non-finite, huge, of a foreign type, action or frame), unknown
deletes, empty arrays and DELETEALL alone, duplicate keys in one array, 10,000 markers in one
array, overlapping obstacles, and a burst of 200 goals while the obstacles change. Every case
ends with the checks of :mod:`robustness_harness` (the node alive, every status keeps the
contract, the next normal goal planned correctly). The cases ``test_node.py`` already covers
(the basic marker actions, the burst without obstacle changes) are extended here, not
repeated.
"""

import math

from apf_dwa_planner.ros.conversions import path_from_msg
from apf_dwa_planner.ros.markers import obstacles_to_markers
from apf_dwa_planner.ros.status import status_values
import numpy as np
import pytest
from robustness_harness import harnesses
from robustness_harness import NORMAL_GOAL
from robustness_harness import own_domain
from robustness_harness import ROCK
from robustness_harness import rocky_harness
from ros_harness import assert_valid_path
from ros_harness import circle_marker
from ros_harness import same_circles
from visualization_msgs.msg import Marker

domain_id = pytest.fixture(name='domain_id')(own_domain)
make_harness = pytest.fixture(name='make_harness')(harnesses)
rocky = pytest.fixture(name='rocky')(rocky_harness)

# ------------------------------------------------------------------------------------------
# Markers
# ------------------------------------------------------------------------------------------

BAD_MARKERS = {
    'x nan': {'x': math.nan},
    'y inf': {'y': -math.inf},
    'scale nan': {'scale': (math.nan, 1.0)},
    'scale inf': {'scale': (1.0, math.inf)},
    'scale zero': {'scale': (0.0, 0.0)},
    'scale negative': {'scale': (-1.0, -1.0)},
    'scale y zero': {'scale': (1.0, 0.0)},
    'scale x negative': {'scale': (-2.0, 1.0)},
    'radius 1e300': {'scale': (1e300, 1e300)},
    'centre 1e12': {'x': 1e12},
    'type 999': {'mtype': 999},
    'type -1': {'mtype': -1},
    'type ARROW': {'mtype': Marker.ARROW},
    'type LINE_STRIP': {'mtype': Marker.LINE_STRIP},
    'type MESH': {'mtype': Marker.MESH_RESOURCE},
    'action 1': {'action': 1},
    'action 99': {'action': 99},
    'action -5': {'action': -5},
    'frame odom': {'frame': 'odom'},
}


@pytest.mark.parametrize('case', list(BAD_MARKERS), ids=list(BAD_MARKERS))
def test_bad_marker_changes_nothing(rocky, case):
    """A bad marker (new key, or replacing ROCK's key) keeps the obstacles and replans nothing."""
    goal = rocky.send_goal(*NORMAL_GOAL)
    rocky.expect_success(goal, NORMAL_GOAL, [ROCK])
    fields = dict({'x': 3.0, 'y': 3.0, 'r': 0.5}, **BAD_MARKERS[case])
    batch = [circle_marker('bad', 7, **fields)]
    if 'mtype' not in BAD_MARKERS[case]:
        # A bad ADD over an existing key keeps the old circle (other types replace it,
        # as RViz replaces the shape; that is a real change, tested elsewhere).
        batch.append(circle_marker('obs', 0, **fields))
    rocky.send_markers(batch)
    rocky.sync_markers([ROCK])
    rocky.status_barrier()
    assert rocky.statuses(goal, 'replan') == []
    rocky.assert_next_goal_planned([ROCK])


def test_delete_unknown_empty_array_and_deleteall_alone(rocky):
    goal = rocky.send_goal(*NORMAL_GOAL)
    rocky.expect_success(goal, NORMAL_GOAL, [ROCK])
    # No change: no replan.
    rocky.send_markers([circle_marker('nobody', 42, action=Marker.DELETE),
                        circle_marker('obs', 1, action=Marker.DELETE),
                        circle_marker('', 0, action=Marker.DELETE)])
    rocky.send_markers([])
    rocky.sync_markers([ROCK])
    rocky.status_barrier()
    assert rocky.statuses(goal, 'replan') == []
    # DELETEALL alone clears: one replan without obstacles.
    rocky.send_markers([Marker(action=Marker.DELETEALL)])
    rocky.expect_success(goal, NORMAL_GOAL, [], trigger='replan')
    # DELETEALL on an empty store, and an empty array, change nothing.
    rocky.send_markers([Marker(action=Marker.DELETEALL)])
    rocky.send_markers([])
    rocky.sync_markers([])
    rocky.status_barrier()
    assert len(rocky.statuses(goal, 'replan')) == 1
    rocky.set_obstacles([ROCK])
    rocky.assert_next_goal_planned([ROCK])


def test_duplicate_keys_in_one_array_last_wins(rocky):
    rocky.send_markers([circle_marker('obs', 0, 9.0, 9.0), circle_marker('obs', 0, *ROCK),
                        circle_marker('dup', 1, 1.0, 3.0), circle_marker('dup', 1, 1.0, -3.0)])
    rocky.sync_markers([ROCK, (1.0, -3.0, 0.5)])
    rocky.assert_next_goal_planned([ROCK, (1.0, -3.0, 0.5)])


def test_ten_thousand_markers_in_one_array(make_harness):
    """A grid of 10,000 small circles the path must weave through, then cleared again."""
    # The far plan takes about 0.55 s here alone and passed the default 1 s timeout under
    # load (other processes on both cores): a test of markers, not of speed, so 5 s.
    rocky = make_harness(timeout=5.0)
    rocky.set_obstacles([ROCK])
    xs = np.arange(-50.0, 50.0) + 0.5
    gx, gy = np.meshgrid(xs, xs)
    grid = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, 0.1)], axis=1)
    goal = rocky.send_goal(*NORMAL_GOAL)
    rocky.expect_success(goal, NORMAL_GOAL, [ROCK])
    markers = obstacles_to_markers(grid, 'map', ns='grid').markers
    rocky.send_markers(markers)
    status, raw, _ = rocky.expect_success(goal, NORMAL_GOAL, grid, trigger='replan')
    assert status_values(status)['obstacles'] == '10000'
    assert same_circles(rocky.node.obstacles(), grid)
    # Another goal through the grid, then everything cleared at once.
    far = (-20.0, 30.0)
    rocky.expect_success(rocky.send_goal(*far), far, grid)
    rocky.set_obstacles([ROCK])
    rocky.assert_next_goal_planned([ROCK])


def test_overlapping_obstacles(rocky):
    """Duplicates, nested circles and a chain of overlapping circles form one wall."""
    wall = [(3.0, y, 0.5) for y in np.arange(-2.0, 2.01, 0.25)]  # heavily overlapping
    wall += [(3.0, 0.0, 0.5), (3.0, 0.0, 0.5), (3.0, 0.0, 0.2), (3.0, 0.0, 1.0)]
    rocky.set_obstacles(wall)
    rocky.assert_next_goal_planned(wall)


# ------------------------------------------------------------------------------------------
# Burst while obstacles change
# ------------------------------------------------------------------------------------------

def test_burst_of_200_goals_while_obstacles_change(make_harness):
    """
    Send 200 goals as fast as possible while the obstacles change.

    A new obstacle array follows every 20 goals and the node is spun now and then: it
    stays responsive, plans the last goal, and its final answer holds for the final
    obstacles.
    """
    h = make_harness()
    h.set_obstacles([ROCK])
    rng = np.random.default_rng(5)
    stamps, goals = [], []
    final = None
    for i in range(200):
        if i % 20 == 0:
            # A fresh set each time; the last one blocks the straight line to the last goal.
            final = np.column_stack([rng.uniform(1.5, 8.0, 6), rng.uniform(-4.0, 4.0, 6),
                                     np.full(6, 0.3)])
            final = final[np.hypot(final[:, 0] - 9.0, final[:, 1]) > 1.0]
            final = np.vstack([final, [(4.5, 0.0, 0.6)]])
            h.send_markers(obstacles_to_markers(final, 'map', ns='obs').markers)
        goal = (9.0, 0.0) if i == 199 else (float(rng.uniform(1.0, 9.0)), 5.5)
        goals.append(goal)
        stamps.append(h.send_goal(*goal))
        if i % 10 == 9:
            h.executor.spin_once(timeout_sec=0.0)
    last = stamps[-1]
    h.spin_until(lambda: same_circles(h.node.obstacles(), final), 'the final obstacles')
    h.wait_status(last, 'goal')
    # Once the barrier's status is in, the latest answer to the last goal is too: its goal
    # status, or a replan when the final obstacles came after it. It must hold for them.
    h.status_barrier()
    answer = [s for s in h.statuses(last) if status_values(s)['trigger'] != 'service'][-1]
    values = status_values(answer)
    assert values['result'] == 'SUCCESS', answer.status[0].message
    assert values['obstacles'] == str(len(final))
    for path in h.paths_for(answer):
        assert_valid_path(path_from_msg(path), (0.0, 0.0), (9.0, 0.0), final)
    # Bounded queue: older goals never overtake newer ones, and not all were kept.
    order = [stamps.index(s.header.stamp) for s in h.status
             if status_values(s).get('trigger') == 'goal' and s.header.stamp in stamps]
    assert order == sorted(order) and len(order) < len(stamps)
    # Responsive: the services answer at once.
    values = h.all_parameter_values()
    assert values['k_att'].double_value == 5.0
    h.audit()
    h.assert_next_goal_planned(final, goal=(9.0, 0.0))
