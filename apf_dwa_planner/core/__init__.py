"""
ROS-free planning core: improved APF with DWA-style escape and path shortening.

The core depends on numpy and scipy only and never imports rclpy or message types.

Examples
--------
>>> from apf_dwa_planner.core import PlannerConfig, plan
>>> result = plan(start=(0.0, 0.0), goal=(3.0, 0.0), obstacles=[], config=PlannerConfig())
>>> result.status
<PlanStatus.SUCCESS: 'SUCCESS'>

"""

from apf_dwa_planner.core.config import CORE_PARAMETERS
from apf_dwa_planner.core.config import ESCAPE_MODES
from apf_dwa_planner.core.config import ParameterSpec
from apf_dwa_planner.core.config import PlannerConfig
from apf_dwa_planner.core.config import SHORTENING_MODES
from apf_dwa_planner.core.planner import METHODS
from apf_dwa_planner.core.planner import plan
from apf_dwa_planner.core.result import Escape
from apf_dwa_planner.core.result import MinimumReason
from apf_dwa_planner.core.result import PlanResult
from apf_dwa_planner.core.result import PlanStatus

__all__ = [
    'CORE_PARAMETERS', 'ESCAPE_MODES', 'Escape', 'METHODS', 'MinimumReason', 'ParameterSpec',
    'PlanResult', 'PlanStatus', 'PlannerConfig', 'SHORTENING_MODES', 'plan',
]
