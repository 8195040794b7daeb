"""
The node's one log line per answer, written without rclpy's search for its caller.

``RcutilsLogger.info`` finds the calling function, file and line on every call with
``inspect.getframeinfo``, which reads the caller's source lines; on this project's machine
that is about 0.4 ms of a 0.43 ms log line, with the GIL held, on the planning thread, while
the next goal waits for the executor (``bench/ros_roundtrip.py`` shows the line as "(after
the answer) the log line"). :class:`LineLogger` writes the same record through the same
rcutils call that ``RcutilsLogger.log`` ends in, with the caller given once (the answer's
function in :mod:`~apf_dwa_planner.ros.outputs`), after the same severity check: the line
reaches the console, the log file and ``/rosout`` as before, with the node's logger name.
The logging filters of rclpy (``once``, ``throttle_duration_sec``, ``skip_first``) are not
used for these lines. Where this rclpy has no such call, the logger's own methods are used.
"""

from __future__ import annotations

from typing import Any, Callable, Optional

from rclpy.impl.implementation_singleton import rclpy_implementation
from rclpy.impl.rcutils_logger import RcutilsLogger
from rclpy.logging import LoggingSeverity

_RCUTILS_LOG: Optional[Callable[..., Any]] = getattr(rclpy_implementation,
                                                     'rclpy_logging_rcutils_log', None)
"""The rcutils call that ``RcutilsLogger.log`` makes last, or ``None`` where there is none."""


class LineLogger:
    """
    Info and warning lines of a node's logger, given their caller once.

    Parameters
    ----------
    logger : RcutilsLogger
        The node's logger (``node.get_logger()``): its name and level are used.
    function, file_path : str
        The caller that the records name (what rclpy would find by inspection).
    line : int
        Its line number.

    """

    def __init__(self, logger: RcutilsLogger, function: str, file_path: str, line: int
                 ) -> None:
        self.logger = logger
        self._caller = (function, file_path, line)

    @property
    def direct(self) -> bool:
        """Whether lines bypass rclpy's caller search (the rcutils call exists)."""
        return _RCUTILS_LOG is not None

    def info(self, message: str) -> None:
        """Log ``message`` at INFO."""
        self._log(LoggingSeverity.INFO, message)

    def warning(self, message: str) -> None:
        """Log ``message`` at WARN."""
        self._log(LoggingSeverity.WARN, message)

    def _log(self, severity: LoggingSeverity, message: str) -> None:
        logger = self.logger
        if _RCUTILS_LOG is None:
            logger.log(message, severity)
            return
        if not logger.is_enabled_for(severity):
            return
        _RCUTILS_LOG(severity, logger.name, message, *self._caller)
