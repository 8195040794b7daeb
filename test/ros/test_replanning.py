"""
The parts of a moving robot's planner without a node: replanning policy, starts, map worker.

:mod:`apf_dwa_planner.ros.replanning` (trim, blocked, hysteresis, way round, arrival),
:mod:`apf_dwa_planner.ros.start_tracker` (newest start, age, frames, the messages that say what
to send), :mod:`apf_dwa_planner.ros.map_worker` (newest only, refused, unchanged, re-derived)
and :mod:`apf_dwa_planner.ros.plan_markers`. No ROS graph: messages are built and read
directly; the worker is a plain thread, waited for with bounded waits.
"""

from pathlib import Path
import threading
import time

from apf_dwa_planner.core import plan
from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.core.grid import OccupancyMap
from apf_dwa_planner.core.grid import PreparedMap
from apf_dwa_planner.ros.map_conversions import map_msg
from apf_dwa_planner.ros.map_worker import MapWorker
from apf_dwa_planner.ros.plan_markers import planning_markers
from apf_dwa_planner.ros.replanning import arrived
from apf_dwa_planner.ros.replanning import path_blocked
from apf_dwa_planner.ros.replanning import PathKeeper
from apf_dwa_planner.ros.replanning import project
from apf_dwa_planner.ros.replanning import trim
from apf_dwa_planner.ros.replanning import way_changed
from apf_dwa_planner.ros.replanning import way_out
from apf_dwa_planner.ros.start_tracker import default_start_note
from apf_dwa_planner.ros.start_tracker import StartTracker
from apf_dwa_planner.ros.status import PATH_TRIGGERS
from apf_dwa_planner.ros.status import RESULT_CODES
from apf_dwa_planner.tools import maps
from geometry_msgs.msg import Pose
import numpy as np
import pytest
from std_msgs.msg import Header
from visualization_msgs.msg import Marker

S = 1_000_000_000   # ns per s
CONTRACT = Path(__file__).resolve().parents[2] / 'apf_dwa_msgs_notes' / 'README.md'
NO_CIRCLES = np.zeros((0, 3))
DETOUR = np.array([[0.0, 0.0], [2.0, 2.0], [4.0, 0.0]])     # 5.657 m round a rock at (2, 0)


def pose(x, y):
    msg = Pose()
    msg.position.x, msg.position.y = float(x), float(y)
    msg.orientation.w = 1.0
    return msg


def header(frame='map', sec=0, nanosec=0):
    msg = Header(frame_id=frame)
    msg.stamp.sec, msg.stamp.nanosec = sec, nanosec
    return msg


# --- trimming, blocked paths, the hysteresis ---------------------------------------------

def test_project_and_trim_start_at_the_robots_place_on_the_path():
    index, closest, distance = project(DETOUR, (3.0, 1.5))
    assert index == 1 and distance == pytest.approx(np.hypot(0.25, 0.25))
    np.testing.assert_allclose(closest, [2.75, 1.25])
    trimmed, gap = trim(DETOUR, (3.0, 1.5))
    np.testing.assert_allclose(trimmed, [[2.75, 1.25], [4.0, 0.0]])
    assert gap == pytest.approx(distance)
    on_vertex, _ = trim(DETOUR, (2.0, 2.0))           # no zero-length first segment
    np.testing.assert_allclose(on_vertex, [[2.0, 2.0], [4.0, 0.0]])
    at_goal, _ = trim(DETOUR, (5.0, -1.0))
    np.testing.assert_allclose(at_goal, [[4.0, 0.0]])


def test_a_path_is_blocked_by_a_circle_or_a_cell_within_the_margin():
    line = np.array([[0.0, 0.0], [4.0, 0.0]])
    assert not path_blocked(line, np.array([[2.0, 1.0, 0.5]]), None, 0.2)
    assert path_blocked(line, np.array([[2.0, 0.6, 0.5]]), None, 0.2)
    assert not path_blocked(line[:1], np.array([[0.0, 0.0, 0.5]]), None, 0.2)  # a point
    values = np.zeros((40, 100), dtype=np.int8)            # 5 x 2 m at 0.05 m, origin (0, -1)
    grid = PreparedMap(OccupancyMap.from_values(values, 0.05, (-0.5, -1.0, 0.0)))
    assert not path_blocked(line, NO_CIRCLES, grid, 0.2)
    values[24, 50] = 100                                    # a cell 0.2-0.25 m above y = 0
    grid = PreparedMap(OccupancyMap.from_values(values, 0.05, (-0.5, -1.0, 0.0)))
    assert path_blocked(line, NO_CIRCLES, grid, 0.2)
    assert not path_blocked(line, NO_CIRCLES, grid, 0.1)


def straight(start, goal=(4.0, 0.0), obstacles=()):
    result = plan(start, goal, obstacles, PlannerConfig())
    assert result.success, result.message
    return result


def test_the_current_path_is_kept_unless_blocked_or_clearly_longer():
    keeper = PathKeeper()
    robot = (1.0, 1.0)                                      # on DETOUR's first leg
    first = keeper.choose(straight(robot), robot, 0.1, NO_CIRCLES, None, 0.2)
    assert not first.kept and first.note == ''             # nothing current: the new plan
    keeper.keep(DETOUR, DETOUR)
    # The rest is 1.414 + 2.828 = 4.243 m; straight from (1, 1) is 3.162 m: 25 % shorter.
    assert not keeper.choose(straight(robot), robot, 0.1, NO_CIRCLES, None, 0.2).kept
    kept = keeper.choose(straight(robot), robot, 0.3, NO_CIRCLES, None, 0.2)
    assert kept.kept and 'replan_hysteresis = 0.3' in kept.note
    np.testing.assert_allclose(kept.optimized, [[1.0, 1.0], [2.0, 2.0], [4.0, 0.0]])
    np.testing.assert_allclose(kept.raw, kept.optimized)
    rock = np.array([[3.0, 1.0, 0.3]])                      # on the second leg: blocked
    blocked = keeper.choose(straight(robot, obstacles=rock), robot, 0.3, rock, None, 0.2)
    assert not blocked.kept and 'blocked' in blocked.note
    beside = np.array([[1.6, 0.6, 0.3]])                    # on the step onto the path
    off = (1.5, 0.0)
    assert not keeper.choose(straight(off), off, 0.9, beside, None, 0.2).kept
    keeper.clear()
    assert not keeper.choose(straight(robot), robot, 0.9, NO_CIRCLES, None, 0.2).kept


def test_empty_paths_clear_the_keeper():
    keeper = PathKeeper()
    keeper.keep(DETOUR, DETOUR)
    keeper.keep(np.zeros((0, 2)), np.zeros((0, 2)))
    assert keeper.optimized is None


def test_the_way_round_changes_by_length_or_by_midpoint():
    rest = DETOUR
    assert not way_changed(rest, rest)
    assert way_changed(rest, np.array([[0.0, 0.0], [4.0, 0.0]]))           # 29 % shorter
    mirrored = DETOUR * [1.0, -1.0]                                          # same length
    assert way_changed(rest, mirrored)                                      # 4 m apart
    assert not way_changed(rest, mirrored, midpoint_gap=5.0)
    assert not way_changed(rest, np.array([[2.0, 2.0], [4.0, 0.0]]))       # the rest itself


def test_the_way_out_plans_from_the_nearest_point_that_keeps_the_margin():
    rock = [(0.0, 0.0, 1.0)]
    robot = (1.16, 0.0)                        # 0.16 m from the rock: START_OCCUPIED
    assert plan(robot, (4.0, 0.0), rock, PlannerConfig()).status.name == 'START_OCCUPIED'
    tried = []

    def plan_from(start):
        tried.append(start)
        return plan(start, (4.0, 0.0), rock, PlannerConfig())

    start, result = way_out(robot, 0.2, plan_from)
    assert result.success and np.hypot(*start) - 1.0 >= 0.2
    assert start == pytest.approx((1.21, 0.0))  # the first ring, straight away from the rock
    assert len(tried) == 1
    inside = (0.5, 0.0)                         # 0.5 m inside: no point within 0.2 m helps
    assert way_out(inside, 0.2, lambda s: plan(s, (4.0, 0.0), rock, PlannerConfig())) is None


def test_arrival_is_within_the_tolerance():
    assert arrived((1.0, 0.2), (1.0, 0.0), 0.25)
    assert arrived((1.0, 0.25), (1.0, 0.0), 0.25)
    assert not arrived((1.0, 0.26), (1.0, 0.0), 0.25)


# --- the start --------------------------------------------------------------------------

def test_the_newest_start_wins_and_a_stream_makes_old_starts_stale():
    starts = StartTracker('map', (0.0, 0.0), given=False, now_ns=10 * S)
    assert starts.start.default and starts.start.source == 'parameter'
    assert starts.fresh(10_000 * S, 1.0)              # no stream yet: any age is fine
    assert starts.take(pose(1, 2), header(), 'initialpose', 11 * S) is None
    assert starts.start.source == 'initialpose' and not starts.stream_seen
    assert starts.take(pose(3, 4), header(sec=20), 'pose', 21 * S) is None
    assert starts.stream_seen and starts.start.xy == (3.0, 4.0)
    assert starts.age(21 * S) == pytest.approx(1.0)   # from the stamp, not the arrival
    assert starts.fresh(21 * S, 1.0) and not starts.fresh(21 * S + 1, 1.0)
    assert starts.fresh(10_000 * S, 0.0)               # 0: no limit
    message = starts.stale_message(24 * S, 1.0, '/robot/apf_dwa_planner')
    for words in ('no start', 'pose (pose, at (3.000, 4.000)) is 4 s old',
                  'pose_timeout = 1 s', 'pose, odom or initialpose',
                  'ros2 param set /robot/apf_dwa_planner start "[x, y]"'):
        assert words in message, (words, message)
    assert 'clock mismatch' in starts.stale_message(5000 * S, 1.0, '/n')
    starts.set_parameter((5.0, 5.0), 30 * S)           # a set is the newest start, now
    assert starts.start.xy == (5.0, 5.0) and starts.fresh(30 * S, 1.0)
    assert not starts.start.default
    assert starts.take(pose(6, 6), header(), 'pose', 40 * S) is None   # zero stamp: arrival
    assert starts.age(40 * S) == 0.0
    assert starts.take(pose(-500, 900), header(), 'pose', 41 * S) is None    # a jump is fine


@pytest.mark.parametrize('source, frame, words', [
    ('odom', 'odom', "odom is in frame 'odom', not the planning frame 'map'"),
    ('odom', '', "odom is in frame '', not the planning frame 'map'"),
    ('pose', 'odom', "pose is in frame 'odom' but the planner works in 'map'"),
    ('initialpose', 'base_link', "initialpose is in frame 'base_link'"),
])
def test_poses_in_another_frame_are_refused(source, frame, words):
    starts = StartTracker('map', (0.0, 0.0), given=True, now_ns=0)
    problem = starts.take(pose(1, 1), header(frame), source, S)
    assert words in problem
    assert starts.start.xy == (0.0, 0.0) and not starts.stream_seen


def test_pose_values_are_checked_like_goals():
    starts = StartTracker('map', (0.0, 0.0), given=True, now_ns=0)
    assert 'finite' in starts.take(pose(float('nan'), 0), header(), 'pose', S)
    assert '1e+09' in starts.take(pose(2e9, 0), header(), 'pose', S)
    assert starts.take(pose(1, 1), header('map'), 'odom', S) is None


def test_the_default_start_note_names_the_parameter_never_set():
    never = StartTracker('map', (0.0, 0.0), given=False, now_ns=0).start
    note = default_start_note(never, '/apf_dwa_planner')
    assert 'never set' in note and 'ros2 param set /apf_dwa_planner start' in note
    assert default_start_note(StartTracker('map', (0.0, 0.0), True, 0).start, '/a') == ''


# --- the map worker ---------------------------------------------------------------------

class Woken:
    """Counts the worker's wake-ups; waits for them with a bound."""

    def __init__(self):
        self.event = threading.Event()

    def __call__(self):
        self.event.set()

    def outcomes(self, worker, count, timeout=30.0):
        found = []
        while len(found) < count:
            assert self.event.wait(timeout), f'{len(found)} of {count} outcomes'
            self.event.clear()
            found += worker.outcomes()
        return found


@pytest.fixture
def worker():
    woken = Woken()
    made = MapWorker('map', (65, True), woken)
    made.woken = woken
    yield made
    made.close()


ROOM = maps.room_with_door()


def room_msg(stamp, values=ROOM.values, frame='map'):
    return map_msg(values, ROOM.resolution, ROOM.origin, frame, stamp)


def test_the_worker_prepares_refuses_and_knows_the_same_map(worker):
    worker.submit(room_msg((1, 0)), 5)
    (ready,) = worker.woken.outcomes(worker, 1)
    assert ready.kind == 'ready' and ready.values.stamp == (1, 0)
    assert ready.prepared.grid.shape == (200, 240) and ready.received_ns == 5
    worker.submit(room_msg((2, 0)), 6)
    (same,) = worker.woken.outcomes(worker, 1)
    assert same.kind == 'unchanged' and same.prepared is None and same.values.stamp == (2, 0)
    worker.submit(room_msg((3, 0), frame='odom'), 7)
    (refused,) = worker.woken.outcomes(worker, 1)
    assert refused.kind == 'refused' and "'odom'" in refused.error
    worker.rederive((65, False), 8)                   # the newest accepted map, a new rule
    (rederived,) = worker.woken.outcomes(worker, 1)
    assert rederived.kind == 'rederived' and rederived.rule == (65, False)
    assert rederived.values.stamp == (2, 0)
    assert not worker.busy


def test_only_the_newest_waiting_map_is_prepared(worker):
    big = np.zeros((1500, 1500), dtype=np.int8)        # long enough to queue behind
    worker.submit(map_msg(big, 0.05, (0.0, 0.0, 0.0), 'map', (1, 0)), 1)
    deadline = time.monotonic() + 10.0
    while worker._pending is not None:                 # the worker has taken the big map
        assert time.monotonic() < deadline, 'the worker never took the big map'
        time.sleep(0.001)
    for k in range(2, 8):
        worker.submit(room_msg((k, 0), values=np.where(ROOM.values > 0, 100, k)), k)
    outcomes = []
    while worker.busy or not outcomes or outcomes[-1].values.stamp != (7, 0):
        outcomes += worker.woken.outcomes(worker, 1)
    stamps = [o.values.stamp for o in outcomes]
    assert stamps[0] == (1, 0) and stamps[-1] == (7, 0)
    assert len(stamps) < 7, stamps                    # some waiting maps were superseded
    assert all(o.kind == 'ready' for o in outcomes)


# --- the planning markers ---------------------------------------------------------------

def test_planning_markers_show_minima_escapes_and_hit_points_by_namespace():
    result = plan((0.0, 0.0), (6.0, 0.0), [(3.0, 0.0, 1.0)], PlannerConfig())
    assert result.success and result.escapes
    array = planning_markers(result, header(sec=7))
    first, rest = array.markers[0], array.markers[1:]
    assert first.action == Marker.DELETEALL
    by_ns = {}
    for marker in rest:
        by_ns.setdefault(marker.ns, []).append(marker)
        assert marker.header.stamp.sec == 7 and marker.header.frame_id == 'map'
    assert set(by_ns) == {'local_minima', 'hit_points', 'escape_boundary'}
    (minima,) = by_ns['local_minima']
    assert minima.type == Marker.SPHERE_LIST and len(minima.points) == len(result.escapes)
    escape = result.escapes[0]
    assert (minima.points[0].x, minima.points[0].y) == pytest.approx(escape.point)
    (segment,) = by_ns['escape_boundary'][:1]
    assert segment.type == Marker.LINE_STRIP
    assert len(segment.points) == escape.end_index - escape.start_index + 1
    (hits,) = by_ns['hit_points']
    assert (hits.points[0].x, hits.points[0].y) == pytest.approx(
        tuple(result.raw_path[escape.hit_index]))
    plain = plan((0.0, 0.0), (6.0, 0.0), [], PlannerConfig())
    assert [m.action for m in planning_markers(plain, header()).markers] == [Marker.DELETEALL]


def test_the_message_contract_names_every_code_trigger_topic_and_key():
    text = CONTRACT.read_text(encoding='utf-8')
    names = [*RESULT_CODES, *PATH_TRIGGERS, 'service', 'pose', 'odom', 'planning_markers',
             'cancel', 'std_srvs/srv/Trigger', 'pose_timeout', 'replan_period',
             'replan_hysteresis', 'arrival_tolerance', 'start_source', 'path',
             'local_minima', 'hit_points', 'escape_boundary', 'escape_navigation']
    assert [n for n in names if f'`{n}`' not in text] == []
