"""
Robustness of the running planner node against bad parameter sets (issue 5), in process.

Through the raw parameter services, as ``ros2 param set`` sends them: every row of the one
table :data:`ros_tables.PARAMETER_REJECTIONS` is refused with its reason (set alone and
atomically) and changes nothing, and an atomic set of good values with one bad one changes
nothing either. Every case ends with the checks of :mod:`robustness_harness` (the node
alive, every status keeps the contract, the next normal goal planned correctly).
"""

import pytest
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType
from robustness_harness import harnesses
from robustness_harness import own_domain
from robustness_harness import ROCK
from robustness_harness import rocky_harness
from ros_tables import PARAMETER_REJECTIONS
from ros_tables import parameter_value

domain_id = pytest.fixture(name='domain_id')(own_domain)
make_harness = pytest.fixture(name='make_harness')(harnesses)
rocky = pytest.fixture(name='rocky')(rocky_harness)

# ------------------------------------------------------------------------------------------
# Parameters through the raw services (as `ros2 param set` sends them)
# ------------------------------------------------------------------------------------------

T = ParameterType


def test_bad_parameter_values_are_rejected_and_change_nothing(rocky):
    """
    Reject every bad value of a raw SetParameters request, changing nothing.

    Each is rejected with a reason naming it (also through SetParametersAtomically), and
    all parameters read back through GetParameters are as before.
    """
    before = rocky.all_parameter_values()
    settings = rocky.node.settings
    for atomically in (False, True):
        for name, kind, value, words in PARAMETER_REJECTIONS:
            case = (name, kind, value, 'atomically' if atomically else 'set')
            result = rocky.set_raw(name, parameter_value(kind, value), atomically)
            assert not result.successful, case
            assert result.reason, case
            for word in words:
                assert word in result.reason, (case, result.reason)
            assert rocky.all_parameter_values() == before, case
            assert rocky.node.settings == settings, case
    # Still alive, still applying good values, still planning right.
    assert rocky.set_raw('k_att', parameter_value(T.PARAMETER_INTEGER, 6)).successful
    assert rocky.all_parameter_values()['k_att'].double_value == 6.0
    rocky.assert_next_goal_planned([ROCK])


def test_mixed_good_and_bad_atomic_set_changes_nothing(rocky):
    before = rocky.all_parameter_values()
    params = [ParameterMsg(name='k_att', value=parameter_value(T.PARAMETER_DOUBLE, 9.0)),
              ParameterMsg(name='method', value=parameter_value(T.PARAMETER_STRING, 'classic')),
              ParameterMsg(name='static_obstacles',
                           value=parameter_value(T.PARAMETER_DOUBLE_ARRAY, [6.0, 0.0, 0.5])),
              ParameterMsg(name='start',
                           value=parameter_value(T.PARAMETER_BOOL_ARRAY, [True, True]))]
    result = rocky.client.set_parameter_messages(params, rocky.DEADLINE, atomically=True)[0]
    assert not result.successful and 'start' in result.reason
    assert rocky.all_parameter_values() == before
    rocky.assert_next_goal_planned([ROCK])
