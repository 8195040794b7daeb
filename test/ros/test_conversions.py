"""Unit tests of the message conversions, the marker store and the status (no DDS, no spinning)."""

import math

from apf_dwa_planner.ros.conversions import marker_circle
from apf_dwa_planner.ros.conversions import orientation_note
from apf_dwa_planner.ros.conversions import path_from_msg
from apf_dwa_planner.ros.conversions import path_headings
from apf_dwa_planner.ros.conversions import path_to_msg
from apf_dwa_planner.ros.conversions import pose_problem
from apf_dwa_planner.ros.conversions import stamp_is_zero
from apf_dwa_planner.ros.conversions import unit_quaternion
from apf_dwa_planner.ros.conversions import yaw_quaternion
from apf_dwa_planner.ros.markers import MarkerStore
from apf_dwa_planner.ros.markers import obstacles_to_markers
from apf_dwa_planner.ros.status import status_array
from apf_dwa_planner.ros.status import status_values
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Pose
from geometry_msgs.msg import Quaternion
import numpy as np
import pytest
from std_msgs.msg import Header
from visualization_msgs.msg import Marker
from visualization_msgs.msg import MarkerArray


def marker(ns='obs', mid=0, x=0.0, y=0.0, sx=1.0, sy=1.0, mtype=Marker.CYLINDER,
           action=Marker.ADD, frame='map'):
    """Build one marker."""
    m = Marker(ns=ns, id=mid, type=mtype, action=action)
    m.header.frame_id = frame
    m.pose.position.x = x
    m.pose.position.y = y
    m.scale.x = sx
    m.scale.y = sy
    m.scale.z = 1.0
    return m


def array(*markers):
    """Build a MarkerArray."""
    return MarkerArray(markers=list(markers))


def rows(store):
    """Obstacles of a store as a list of tuples."""
    return [tuple(r) for r in store.obstacles().tolist()]


def test_add_cylinder_and_sphere_radius_is_half_the_larger_scale():
    store = MarkerStore('map')
    update = store.apply(array(marker(mid=1, x=1.0, y=2.0, sx=1.0, sy=3.0),
                               marker(mid=2, x=-1.0, sx=0.4, sy=0.4, mtype=Marker.SPHERE)))
    assert update.changed and update.applied == 2
    assert rows(store) == [(1.0, 2.0, 1.5), (-1.0, 0.0, 0.2)]


def test_modify_replaces_by_ns_and_id_and_keeps_other_namespaces():
    store = MarkerStore('map')
    store.apply(array(marker(ns='a', mid=1, x=1.0), marker(ns='b', mid=1, x=2.0)))
    update = store.apply(array(marker(ns='a', mid=1, x=5.0, action=Marker.MODIFY)))
    assert update.changed
    assert sorted(rows(store)) == [(2.0, 0.0, 0.5), (5.0, 0.0, 0.5)]
    assert len(store) == 2


def test_identical_add_is_not_a_change():
    store = MarkerStore('map')
    msg = array(marker(mid=1, x=1.0), marker(mid=2, x=3.0))
    assert store.apply(msg).changed
    before = store.obstacles()
    update = store.apply(msg)
    assert not update.changed
    assert store.obstacles() is before  # the cached array is kept


def test_delete_by_key_and_unknown_delete_is_counted():
    store = MarkerStore('map')
    store.apply(array(marker(ns='a', mid=1), marker(ns='a', mid=2, x=4.0)))
    update = store.apply(array(marker(ns='a', mid=1, action=Marker.DELETE),
                               marker(ns='a', mid=99, action=Marker.DELETE),
                               marker(ns='zzz', mid=2, action=Marker.DELETE)))
    assert update.changed
    assert update.unknown_deletes == 2
    assert rows(store) == [(4.0, 0.0, 0.5)]


def test_delete_ignores_type_and_scale():
    store = MarkerStore('map')
    store.apply(array(marker(mid=3)))
    gone = marker(mid=3, mtype=Marker.ARROW, sx=float('nan'), action=Marker.DELETE)
    assert store.apply(array(gone)).changed
    assert len(store) == 0


def test_deleteall_clears_earlier_arrays_and_keeps_later_markers_of_its_array():
    store = MarkerStore('map')
    store.apply(array(marker(ns='a', mid=1)))
    store.apply(array(marker(ns='b', mid=2, x=2.0)))
    update = store.apply(array(marker(mid=0, action=Marker.DELETEALL),
                               marker(ns='c', mid=3, x=7.0)))
    assert update.changed and update.cleared == 1
    assert rows(store) == [(7.0, 0.0, 0.5)]


def test_deleteall_alone_and_empty_array():
    store = MarkerStore('map')
    assert not store.apply(array()).changed
    assert not store.apply(array(marker(action=Marker.DELETEALL))).changed
    store.apply(array(marker(mid=1)))
    assert store.apply(array(marker(action=Marker.DELETEALL))).changed
    assert store.obstacles().shape == (0, 3)


@pytest.mark.parametrize('mtype', [Marker.ARROW, Marker.CUBE, Marker.LINE_STRIP,
                                   Marker.TEXT_VIEW_FACING, Marker.MESH_RESOURCE, 42])
def test_other_types_are_ignored_and_counted(mtype):
    store = MarkerStore('map')
    update = store.apply(array(marker(mid=1, mtype=mtype)))
    assert not update.changed
    assert update.ignored == 1 and update.ignored_types == {mtype}
    assert len(store) == 0


def test_replacing_a_circle_by_another_type_removes_it():
    store = MarkerStore('map')
    store.apply(array(marker(mid=1)))
    update = store.apply(array(marker(mid=1, mtype=Marker.CUBE)))
    assert update.changed and update.ignored == 1
    assert len(store) == 0


@pytest.mark.parametrize('kwargs', [
    {'x': float('nan')}, {'y': float('inf')}, {'sx': float('nan')}, {'sy': -float('inf')},
    {'sx': 0.0}, {'sy': 0.0}, {'sx': -1.0}, {'sx': 0.0, 'sy': 0.0}, {'frame': 'odom'},
])
def test_invalid_markers_are_rejected_and_keep_the_old_state(kwargs):
    store = MarkerStore('map')
    store.apply(array(marker(mid=1, x=1.0)))
    update = store.apply(array(marker(mid=1, **kwargs), marker(mid=2, **kwargs)))
    assert not update.changed
    assert update.rejected == 2
    assert 'marker' in update.first_rejection
    assert rows(store) == [(1.0, 0.0, 0.5)]


def test_unknown_action_is_rejected():
    store = MarkerStore('map')
    update = store.apply(array(marker(action=7)))
    assert update.rejected == 1 and 'action 7' in update.first_rejection
    assert len(store) == 0


def test_empty_marker_frame_is_accepted_and_any_frame_without_planning_frame():
    assert marker_circle(marker(frame=''), 'map')[0] == (0.0, 0.0, 0.5)
    assert marker_circle(marker(frame='odom'), '')[0] == (0.0, 0.0, 0.5)
    circle, reason = marker_circle(marker(frame='odom'), 'map')
    assert circle is None and "'odom'" in reason


def test_ten_thousand_markers_in_one_array():
    store = MarkerStore('map')
    markers = [marker(mid=i, x=float(i % 100), y=float(i // 100), sx=0.2, sy=0.2)
               for i in range(10000)]
    update = store.apply(MarkerArray(markers=markers))
    assert update.changed and update.applied == 10000
    obstacles = store.obstacles()
    assert obstacles.shape == (10000, 3)
    assert not obstacles.flags.writeable
    np.testing.assert_allclose(obstacles[:, 2], 0.1)


def test_clear():
    store = MarkerStore('map')
    assert not store.clear()
    store.apply(array(marker()))
    assert store.clear() and len(store) == 0 and store.keys() == ()


CIRCLES = np.array([[1.0, 2.0, 0.5], [-3.25, 0.0, 1e-6], [1e8, -1e8, 2.5e7], [1.0, 2.0, 0.5]])
"""Circles ``(x, y, r)`` in m for the round trips: tiny and huge values, a repeated row."""


def test_obstacles_to_markers_fields():
    stamp = Time(sec=7, nanosec=9)
    msg = obstacles_to_markers(CIRCLES, 'map', ns='rocks', stamp=stamp, height=0.5,
                               color=(1.0, 0.5, 0.0, 0.75))
    clear, *circles = msg.markers
    assert clear.action == Marker.DELETEALL and clear.header.frame_id == 'map'
    assert [m.id for m in circles] == [0, 1, 2, 3]
    for m, (x, y, r) in zip(circles, CIRCLES.tolist()):
        assert (m.ns, m.type, m.action) == ('rocks', Marker.CYLINDER, Marker.ADD)
        assert m.header.frame_id == 'map' and m.header.stamp == stamp
        assert (m.pose.position.x, m.pose.position.y, m.pose.position.z) == (x, y, 0.0)
        o = m.pose.orientation
        assert (o.x, o.y, o.z, o.w) == (0.0, 0.0, 0.0, 1.0)
        assert (m.scale.x, m.scale.y, m.scale.z) == (2.0 * r, 2.0 * r, 0.5)
        assert (m.color.r, m.color.g, m.color.b, m.color.a) == (1.0, 0.5, 0.0, 0.75)
    # Every marker has its own header: changing one leaves the others alone.
    circles[0].header.frame_id = 'odom'
    assert {m.header.frame_id for m in msg.markers[2:]} == {'map'}
    no_clear = obstacles_to_markers(CIRCLES[:1], 'odom', clear=False)
    assert [(m.ns, m.id, m.action) for m in no_clear.markers] == [('obstacles', 0, Marker.ADD)]
    assert no_clear.markers[0].header.stamp == Time()
    assert obstacles_to_markers(np.zeros((0, 3)), 'map').markers[0].action == Marker.DELETEALL
    assert obstacles_to_markers([], 'map', clear=False).markers == []


def test_obstacles_to_markers_round_trip_through_the_store():
    store = MarkerStore('map')
    store.apply(array(marker(ns='old', mid=5, x=9.0)))
    update = store.apply(obstacles_to_markers(CIRCLES, 'map'))
    assert update.changed and update.cleared == 1 and update.rejected == 0
    np.testing.assert_array_equal(store.obstacles(), CIRCLES)
    # Applying it again changes nothing; a second namespace without DELETEALL adds on top.
    assert not store.apply(obstacles_to_markers(CIRCLES, 'map')).changed
    store.apply(obstacles_to_markers(CIRCLES[:2] + 1.0, 'map', ns='more', clear=False))
    np.testing.assert_array_equal(store.obstacles(), np.vstack([CIRCLES, CIRCLES[:2] + 1.0]))
    # A whole new state replaces both namespaces.
    store.apply(obstacles_to_markers(CIRCLES[2:], 'map'))
    np.testing.assert_array_equal(store.obstacles(), CIRCLES[2:])
    assert store.apply(obstacles_to_markers([], 'map')).changed and len(store) == 0


def test_stamp_is_zero():
    assert stamp_is_zero(Time())
    assert not stamp_is_zero(Time(sec=0, nanosec=1))
    assert not stamp_is_zero(Time(sec=3))


def pose(x=0.0, y=0.0, q=(0.0, 0.0, 0.0, 1.0)):
    """Build a pose."""
    p = Pose()
    p.position.x, p.position.y = x, y
    p.orientation = Quaternion(x=q[0], y=q[1], z=q[2], w=q[3])
    return p


@pytest.mark.parametrize('bad', [{'x': float('nan')}, {'y': float('-inf')},
                                 {'q': (0.0, 0.0, float('nan'), 1.0)},
                                 {'q': (0.0, float('inf'), 0.0, 1.0)}])
def test_pose_problem_refuses_non_finite_values(bad):
    problem = pose_problem(pose(**bad), 'goal')
    assert problem is not None and problem.startswith('goal ')


def test_pose_problem_accepts_any_finite_quaternion():
    assert pose_problem(pose(1.0, 2.0)) is None
    assert pose_problem(pose(q=(0.0, 0.0, 0.0, 0.0))) is None
    assert pose_problem(pose(q=(0.0, 0.0, 3.0, 4.0))) is None


def test_orientation_note_and_unit_quaternion():
    assert orientation_note(Quaternion()) is None
    assert 'zero' in orientation_note(Quaternion(w=0.0))
    assert 'norm 5' in orientation_note(Quaternion(z=3.0, w=4.0))
    q = unit_quaternion(Quaternion(z=3.0, w=4.0))
    assert (q.z, q.w) == pytest.approx((0.6, 0.8))
    assert unit_quaternion(Quaternion(w=0.0)) is None


def test_yaw_quaternion():
    q = yaw_quaternion(math.pi / 2)
    assert (q.x, q.y, q.z, q.w) == pytest.approx((0.0, 0.0, math.sqrt(0.5), math.sqrt(0.5)))


def test_path_headings_follow_the_segments():
    path = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [1.0, 1.0]])
    headings = path_headings(path)
    assert headings == pytest.approx([0.0, math.pi / 2, math.pi / 2, math.pi / 2])
    assert path_headings(np.zeros((1, 2))).tolist() == [0.0]
    assert path_headings(np.zeros((0, 2))).tolist() == []
    assert path_headings(np.ones((4, 2))).tolist() == [0.0] * 4


EAST, NORTH, WEST = 0.0, math.pi / 2, math.pi


@pytest.mark.parametrize('points, expected', [
    # Zero-length segments at the start take the first real heading.
    ([(0, 0), (0, 0), (0, 0), (0, 1), (1, 1)], [NORTH, NORTH, NORTH, EAST, EAST]),
    # In the middle, the heading of the next real segment.
    ([(0, 0), (1, 0), (1, 0), (1, 0), (0, 0)], [EAST, WEST, WEST, WEST, WEST]),
    # At the end, the heading of the last real segment.
    ([(0, 0), (0, 1), (0, 1), (0, 1)], [NORTH, NORTH, NORTH, NORTH]),
    # All three at once.
    ([(2, 2), (2, 2), (3, 2), (3, 2), (3, 3), (3, 3)],
     [EAST, EAST, NORTH, NORTH, NORTH, NORTH]),
    # Two points, and one real segment between repeats.
    ([(0, 0), (-1, 0)], [WEST, WEST]),
    ([(0, 0), (0, 0), (0, -1), (0, -1)], [-NORTH] * 4),
])
def test_path_headings_zero_length_segments(points, expected):
    assert path_headings(np.array(points, dtype=float)) == pytest.approx(expected)


def reference_headings(path):
    """Back-fill the headings point by point, walking backwards (the definition)."""
    n = len(path)
    out = [0.0] * n
    yaws = [math.atan2(b[1] - a[1], b[0] - a[0]) for a, b in zip(path[:-1], path[1:])]
    real = [i for i in range(n - 1) if tuple(path[i]) != tuple(path[i + 1])]
    current = yaws[real[-1]] if real else 0.0
    for i in range(n - 2, -1, -1):
        if i in real:
            current = yaws[i]
        out[i] = current
    if n >= 2:
        out[-1] = out[-2]
    return out


@pytest.mark.parametrize('seed', range(20))
def test_path_headings_match_the_definition_on_random_paths(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(0, 30))
    # Small integer steps: many zero-length segments, anywhere.
    path = np.cumsum(rng.integers(-1, 2, size=(n, 2)), axis=0).astype(float)
    assert path_headings(path).tolist() == reference_headings(path.tolist())


def test_path_to_msg_shares_the_header_and_takes_the_final_orientation():
    header = Header(frame_id='map', stamp=Time(sec=12, nanosec=34))
    path = np.array([[0.0, 0.0], [0.0, 2.0], [3.0, 2.0]])
    final = Quaternion(z=1.0, w=0.0)
    msg = path_to_msg(path, header, final)
    assert msg.header == header
    assert all(p.header == header for p in msg.poses)
    np.testing.assert_array_equal(path_from_msg(msg), path)
    first = msg.poses[0].pose.orientation
    assert (first.z, first.w) == pytest.approx((math.sqrt(0.5), math.sqrt(0.5)))
    assert msg.poses[-1].pose.orientation == final
    last_default = path_to_msg(path, header).poses[-1].pose.orientation
    assert (last_default.z, last_default.w) == pytest.approx((0.0, 1.0))


def test_empty_path_msg():
    msg = path_to_msg(np.zeros((0, 2)), Header(frame_id='map'), Quaternion())
    assert msg.poses == [] and msg.header.frame_id == 'map'
    assert path_from_msg(msg).shape == (0, 2)


def test_status_array():
    header = Header(frame_id='map', stamp=Time(sec=5))
    ok = status_array(header, True, 'SUCCESS', 'fine', [('raw_length', '1.0000')])
    assert ok.header == header and len(ok.status) == 1
    assert ok.status[0].level == DiagnosticStatus.OK
    assert ok.status[0].name == 'apf_dwa_planner'
    assert status_values(ok) == {'result': 'SUCCESS', 'raw_length': '1.0000'}
    bad = status_array(header, False, 'TIMEOUT', 'slow', [])
    assert bad.status[0].level == DiagnosticStatus.ERROR
    assert bad.status[0].values[0].key == 'result'
