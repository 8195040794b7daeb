"""
The rejection tables of the node tests: every parameter set and start-up value it refuses.

Not a test module, imported as ``from ros_tables import ...`` like :mod:`ros_harness`. Each
table is used in process and through a child process:

* :data:`PARAMETER_REJECTIONS`: every rejected parameter set, by ROS type and value, built
  with :func:`parameter_value`; :func:`rejection_id` names its rows.
* :data:`START_UP_REJECTIONS`: every rejected start-up value, turned into the
  ``--ros-args`` of a start by :func:`start_up_args`.
"""

import math
from pathlib import Path
import uuid

from rcl_interfaces.msg import ParameterType
from rcl_interfaces.msg import ParameterValue
from ros_harness import PARAMS_FILE

T = ParameterType
_FIELDS = {
    T.PARAMETER_BOOL: 'bool_value', T.PARAMETER_INTEGER: 'integer_value',
    T.PARAMETER_DOUBLE: 'double_value', T.PARAMETER_STRING: 'string_value',
    T.PARAMETER_BYTE_ARRAY: 'byte_array_value', T.PARAMETER_BOOL_ARRAY: 'bool_array_value',
    T.PARAMETER_INTEGER_ARRAY: 'integer_array_value',
    T.PARAMETER_DOUBLE_ARRAY: 'double_array_value',
    T.PARAMETER_STRING_ARRAY: 'string_array_value',
}


def parameter_value(kind, value):
    """Build a ParameterValue of ROS type ``kind`` holding ``value`` (any type, even 99)."""
    msg = ParameterValue(type=kind)
    if kind in _FIELDS:
        setattr(msg, _FIELDS[kind], value)
    return msg


PARAMETER_REJECTIONS = [
    # (name, ROS type, value, words the reason must hold): every set the node must refuse,
    # changing nothing. Used by test/ros/test_parameters.py (node.set_parameters),
    # test/ros/test_robustness_parameters.py (the raw services, set and atomically) and
    # test/process/test_robustness_process.py (the services of a planner process).
    ('k_att', T.PARAMETER_DOUBLE, -1.0, ['k_att', '-1', '1/s^2']),
    ('k_att', T.PARAMETER_DOUBLE, math.nan, ['k_att', 'nan']),
    ('k_rep', T.PARAMETER_DOUBLE, -math.inf, ['k_rep', 'inf']),
    ('k_att', T.PARAMETER_DOUBLE, 1e7, ['k_att', '1e+06']),
    ('k_att', T.PARAMETER_BOOL, True, ['k_att', 'True']),
    ('k_att', T.PARAMETER_STRING, 'abc', ['k_att', 'abc']),
    ('k_att', T.PARAMETER_STRING, '5.0', ['k_att', '5.0']),
    ('k_att', T.PARAMETER_DOUBLE_ARRAY, [5.0], ['k_att', 'array']),
    ('k_att', T.PARAMETER_NOT_SET, None, []),  # `ros2 param delete`: rclpy's own reason
    ('step_size', T.PARAMETER_DOUBLE, 0.0, ['step_size', '0.0001']),
    ('step_size', T.PARAMETER_DOUBLE, 0.5, ['goal_tolerance', 'step_size']),
    ('safety_margin', T.PARAMETER_DOUBLE, -0.1, ['safety_margin', '-0.1']),
    ('timeout', T.PARAMETER_DOUBLE, 1e9, ['timeout', '3600']),
    ('num_candidates', T.PARAMETER_BOOL, True, ['num_candidates', 'True']),
    ('num_candidates', T.PARAMETER_INTEGER, -360, ['num_candidates', '-360']),
    ('num_candidates', T.PARAMETER_INTEGER, 3, ['num_candidates', '3', '8']),
    ('num_candidates', T.PARAMETER_DOUBLE, 2.5, ['num_candidates', '2.5']),
    ('num_candidates', T.PARAMETER_DOUBLE, 8.5, ['num_candidates', '8.5']),
    ('max_iterations', T.PARAMETER_INTEGER, 0, ['max_iterations', '0']),
    ('max_iterations', T.PARAMETER_INTEGER, 10 ** 12, ['max_iterations', '1000000000000']),
    ('max_iterations', T.PARAMETER_INTEGER, 2 ** 63 - 1, ['max_iterations']),
    ('max_iterations', T.PARAMETER_DOUBLE, 100.0, ['max_iterations', '100.0']),
    ('max_iterations', T.PARAMETER_BOOL, True, ['max_iterations', 'True']),
    ('oscillation_window', T.PARAMETER_INTEGER_ARRAY, [20], ['oscillation_window']),
    ('method', T.PARAMETER_INTEGER, 1, ['method', '1']),
    ('method', T.PARAMETER_STRING, '', ['method', 'improved']),
    ('method', T.PARAMETER_STRING, 'Improved', ['method', 'Improved']),
    ('method', T.PARAMETER_STRING, 'astar', ['method', 'astar']),
    ('method', T.PARAMETER_STRING, 'dwa', ['method', 'dwa']),
    ('shortening', T.PARAMETER_STRING, 'none', ['shortening', 'none']),
    ('shortening', T.PARAMETER_STRING, 'bogus', ['shortening', 'bogus']),
    ('shortening', T.PARAMETER_STRING_ARRAY, ['paper'], ['shortening']),
    ('replan_on_obstacle_change', T.PARAMETER_INTEGER, 1, ['replan_on_obstacle_change']),
    ('replan_on_obstacle_change', T.PARAMETER_STRING, 'true', ['replan_on_obstacle_change']),
    ('replan_on_obstacle_change', T.PARAMETER_STRING, 'yes',
     ['replan_on_obstacle_change', 'yes']),
    ('start', T.PARAMETER_BOOL_ARRAY, [True, False], ['start', 'bool', 'True']),
    ('start', T.PARAMETER_BYTE_ARRAY, [b'\x01', b'\x02'], ['start']),
    ('start', T.PARAMETER_STRING_ARRAY, ['1', '2'], ['start']),
    ('start', T.PARAMETER_DOUBLE_ARRAY, [1.0], ['start', '1 values']),
    ('start', T.PARAMETER_DOUBLE_ARRAY, [math.nan, 0.0], ['start', 'nan']),
    ('start', T.PARAMETER_DOUBLE_ARRAY, [0.0, math.inf], ['start', 'inf']),
    ('start', T.PARAMETER_DOUBLE_ARRAY, [1e300, 0.0], ['start', '1e+09']),
    ('start', T.PARAMETER_DOUBLE_ARRAY, [1.0, 2.0, 3.0], ['start', '3 values']),
    ('start', T.PARAMETER_DOUBLE, 1.0, ['start']),
    ('static_obstacles', T.PARAMETER_DOUBLE_ARRAY, [1.0, 2.0, -1.0], ['static_obstacles', '-1']),
    ('static_obstacles', T.PARAMETER_DOUBLE_ARRAY, [1.0, 1.0, math.inf], ['static_obstacles']),
    ('static_obstacles', T.PARAMETER_DOUBLE_ARRAY, [1.0, 1.0, 1e300],
     ['static_obstacles', '1e+09']),
    ('static_obstacles', T.PARAMETER_DOUBLE_ARRAY, [1.0, 2.0, 0.0],
     ['static_obstacles', 'radius', '0']),
    ('static_obstacles', T.PARAMETER_DOUBLE_ARRAY, [1.0, 2.0, 3.0, 4.0],
     ['static_obstacles', '4 values']),
    ('static_obstacles', T.PARAMETER_DOUBLE_ARRAY, [1.0, 2.0, 0.5, 3.0, 4.0, -1.0],
     ['static_obstacles', 'obstacle 1', '-1']),
    ('static_obstacles', T.PARAMETER_BOOL_ARRAY, [True, True, True], ['static_obstacles']),
    ('world_bounds', T.PARAMETER_DOUBLE_ARRAY, [5.0, 5.0, 0.0, 0.0], ['world_bounds']),
    ('world_bounds', T.PARAMETER_DOUBLE_ARRAY, [0.0, 0.0, 1.0], ['world_bounds', '3 values']),
    ('world_bounds', T.PARAMETER_DOUBLE_ARRAY, [0.0, 0.0, math.inf, 1.0], ['world_bounds']),
    ('goal_tolerance', T.PARAMETER_DOUBLE, 0.05, ['goal_tolerance', 'step_size']),
    ('occupied_threshold', T.PARAMETER_INTEGER, 0, ['occupied_threshold', '>= 1', '0']),
    ('occupied_threshold', T.PARAMETER_INTEGER, 101, ['occupied_threshold', '<= 100', '101']),
    ('occupied_threshold', T.PARAMETER_INTEGER, -1, ['occupied_threshold', '-1']),
    ('occupied_threshold', T.PARAMETER_STRING, 'abc', ['occupied_threshold', 'abc']),
    ('occupied_threshold', T.PARAMETER_DOUBLE, 50.5, ['occupied_threshold', '50.5']),
    ('occupied_threshold', T.PARAMETER_BOOL, True, ['occupied_threshold', 'True']),
    ('unknown_is_obstacle', T.PARAMETER_INTEGER, 0, ['unknown_is_obstacle', '0']),
    ('unknown_is_obstacle', T.PARAMETER_STRING, 'false', ['unknown_is_obstacle', 'false']),
    ('frame_id', T.PARAMETER_STRING, 'odom', ['frame_id', 'read-only']),
    ('frame_id', T.PARAMETER_STRING, '', ['frame_id']),
    ('no_such_parameter', T.PARAMETER_DOUBLE, 1.0, []),
]


def rejection_id(row):
    """Return a test id for a row of :data:`PARAMETER_REJECTIONS`."""
    name, kind, value, _ = row
    return f'{name}-{kind}-{value!r}'[:60]


START_UP_REJECTIONS = {
    # case: (lines under ros__parameters of a params file, or '-p', words of the one error
    # line). Used in process by test/ros/test_parameters.py and through the planner
    # executable by test/process/test_robustness_process.py.
    'out of range k_att': (['k_att: -1.0'], ['k_att', '-1']),
    'wrong type string': (['k_att: abc'], ['k_att', 'abc']),
    'wrong type string for integer': (['num_candidates: many'], ['num_candidates', 'many']),
    'wrong type double for integer': (['max_iterations: 1.5'], ['max_iterations', '1.5']),
    'wrong type integer for bool': (['replan_on_obstacle_change: 3'],
                                    ['replan_on_obstacle_change', '3']),
    'wrong type integer for string': (['method: 1'], ['method', '1']),
    'wrong type bools for start': (['start: [true, false]'], ['start', 'bool']),
    'wrong type mixed list': (['start: [1.0, "a"]'], ['start', 'line 3']),
    'wrong type list for double': (['k_att: [1.0, 2.0]'], ['k_att', 'array']),
    'nan': (['k_att: .nan'], ['k_att', 'nan']),
    'inf': (['k_rep: .inf'], ['k_rep', 'inf']),
    'out of range timeout': (['timeout: 0.0'], ['timeout', '0.0001']),
    'out of range num_candidates': (['num_candidates: 2'], ['num_candidates', '8']),
    'out of range safety_margin': (['safety_margin: -0.1'], ['safety_margin', '-0.1']),
    'out of range start': (['start: [1.0e+300, 0.0]'], ['start', '1e+09']),
    'out of range obstacle': (['static_obstacles: [1.0, 1.0, 1.0e+300]'],
                              ['static_obstacles', '1e+09']),
    'zero radius': (['static_obstacles: [1.0, 1.0, 0.0]'], ['static_obstacles', 'radius']),
    'obstacle not a triple': (['static_obstacles: [1.0, 2.0]'], ['static_obstacles']),
    'cross-field step_size': (['step_size: 0.5'], ['step_size', 'goal_tolerance']),
    'cross-field tolerance': (['goal_tolerance: 0.01'], ['goal_tolerance', 'step_size']),
    'cross-field both given': (['step_size: 0.3', 'goal_tolerance: 0.2'],
                               ['goal_tolerance', 'step_size']),
    'cross-field bounds': (['world_bounds: [5.0, 5.0, 0.0, 0.0]'], ['world_bounds']),
    'unknown method': (['method: astar'], ['method', 'astar', 'improved']),
    'unknown shortening': (['shortening: fastest'], ['shortening', 'fastest', 'paper']),
    'out of range occupied_threshold': (['occupied_threshold: 0'], ['occupied_threshold', '0']),
    'empty frame': (['frame_id: ""'], ['frame_id']),
    'bad -p override': ('-p', ['k_att']),
}


def start_up_args(case, folder):
    """Return the ``--ros-args`` of a case of :data:`START_UP_REJECTIONS` (writes its file)."""
    lines, _ = START_UP_REJECTIONS[case]
    if lines == '-p':
        return ['--params-file', str(PARAMS_FILE), '-p', 'k_att:=-2.0']
    params = Path(folder) / f'{uuid.uuid4().hex[:8]}.yaml'
    params.write_text('apf_dwa_planner:\n  ros__parameters:\n' + ''.join(
        f'    {line}\n' for line in lines), encoding='utf-8')
    return ['--params-file', str(params)]
