"""
What the ``planner`` process needs around the node: its life, the spin loop, start errors.

:func:`run_node` is the body of the ``planner`` executable (``PlannerNode``'s ``main``):
init, the node, :func:`spin`, a clean shutdown. :func:`spin` serves the node until shutdown
and survives a failing callback; :func:`init_error_line` turns a failed ``rclpy.init`` into
the one FATAL line the process prints, naming the params file line at fault
(:func:`params_file_problem`).
"""

from __future__ import annotations

import signal
import sys
import traceback
from typing import Callable, Iterator, List, Optional, Sequence, Tuple

from apf_dwa_planner.ros.parameters import coerce
from apf_dwa_planner.ros.parameters import NODE_NAME
from apf_dwa_planner.ros.parameters import ParameterError
from apf_dwa_planner.ros.parameters import SPECS
from apf_dwa_planner.ros.parameters import value_problem
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.executors import SingleThreadedExecutor
from rclpy.logging import get_logger
from rclpy.logging import get_logger_level
from rclpy.logging import LoggingSeverity
from rclpy.logging import set_logger_level
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
import yaml

SPIN_TIMEOUT = 0.1
"""Longest wait in s of one spin, so that SIGINT and SIGTERM are noticed at once."""


def raise_on_signals() -> None:
    """
    Make SIGINT and SIGTERM raise :class:`KeyboardInterrupt` in the main thread.

    Also where the process started with SIGINT ignored (a background job of a shell without
    job control, and its children), for which Python installs no handler of its own.
    """
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.default_int_handler)


def spin(node: Node) -> None:
    """
    Serve the node until shutdown; a failing callback is logged, and the node goes on.

    ``rclpy.spin`` ends at the first exception a callback raises, which would take the
    node down for a single malformed request that rclpy itself cannot handle (for
    example a ``SetParameters`` request with an unknown ``ParameterValue.type``, which
    raises in rclpy's parameter service). Here such an error is logged at ERROR with its
    traceback, so that a bug stays visible, and the next callbacks are served. SIGINT, an
    external shutdown, and any error after the context was shut down end the loop.
    """
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    try:
        while rclpy.ok():
            try:
                executor.spin_once(timeout_sec=SPIN_TIMEOUT)
            except (KeyboardInterrupt, ExternalShutdownException):
                raise
            except Exception as error:
                if not rclpy.ok():
                    return
                node.get_logger().error(
                    f'a callback failed and was skipped: {type(error).__name__}: {error}\n'
                    f'{traceback.format_exc()}')
    finally:
        executor.shutdown()


def run_node(make_node: Callable[[], Node], args: Optional[List[str]] = None) -> int:
    """
    Run a node until SIGINT, SIGTERM or shutdown; the body of the ``planner`` executable.

    Parameters
    ----------
    make_node : callable
        Builds the node (after ``rclpy.init``); may raise :class:`ParameterError`.
    args : list of str, optional
        Command-line arguments (``--ros-args ...``); ``sys.argv`` when omitted.

    Returns
    -------
    int
        0 after a clean shutdown (SIGINT or SIGTERM included), 1 when a parameter given at
        start-up is invalid (one error line names it, no traceback) or the ROS arguments
        cannot be parsed (one error line, quoting the params file line at fault).

    """
    # rcl logs its own "Failed to parse global arguments" line before rclpy.init raises;
    # keep it quiet so that a bad params file gives exactly one error line (ours). Log
    # levels given with --ros-args --log-level are applied by init and win.
    set_logger_level('rcl', LoggingSeverity.FATAL)
    try:
        # rclpy's own SIGINT handling triggers the executors' guard conditions from a thread
        # of its own, which can race the executor's shutdown and crash the process (about 1
        # in 100 SIGINTs here). Without it SIGINT raises KeyboardInterrupt in this thread and
        # SIGTERM is mapped to the same; the spin loop wakes every SPIN_TIMEOUT to notice.
        # SIGINT's handler is installed here too: a process started with SIGINT ignored (a
        # background job of a shell without job control, and its children) gets none from
        # Python, and would then only stop when killed; rclpy's handler catches it always.
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        raise_on_signals()
    except Exception as error:  # rclpy's RCLError (a private type): bad --ros-args or file
        line = init_error_line(error, sys.argv if args is None else args)
        get_logger(NODE_NAME).fatal(f'cannot start: {line}')
        return 1
    finally:
        if get_logger_level('rcl') == LoggingSeverity.FATAL:
            set_logger_level('rcl', LoggingSeverity.UNSET)
    node = None
    try:
        node = make_node()
        spin(node)
    except ParameterError as error:
        get_logger(NODE_NAME).fatal(f'invalid parameter: {error}')
        return 1
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if rclpy.ok():
            raise
        # SIGINT or SIGTERM shut the context down while a callback was running and its
        # next publish failed: that is a normal shutdown, not an error.
    finally:
        if node is not None:
            node.destroy_node()     # a plan in progress on the worker publishes nothing
        try:
            rclpy.try_shutdown()
        except Exception:  # rclpy's RCLError: the SIGINT handler shut the context down
            pass           # between try_shutdown's check and its call; it is down either way
    return 0


def init_error_line(error: Exception, args: Sequence[str]) -> str:
    """
    Shorten rcl's error for a failed ``rclpy.init`` to one readable line.

    Drops rcl's C source locations (``, at /.../parse.c:435``) and, when a params file was
    given, quotes the line of the file that holds a value the schema refuses or that YAML
    cannot read (:func:`params_file_problem`), so that the
    offending parameter is named.

    Parameters
    ----------
    error : Exception
        What ``rclpy.init`` raised.
    args : sequence of str
        The command-line arguments given to ``rclpy.init``.

    Returns
    -------
    str
        One line, for example ``failed to initialize rcl: Couldn't parse params file:
        '--params-file bad.yaml'. Error: Sequence should be of same type. Value type
        'string' do not belong at line_num 3 (line 3 of bad.yaml: start: [1.0, 'a'])``.

    """
    text = ' '.join(str(error).split(', at /')[0].split())
    files = [args[i + 1] for i in range(len(args) - 1) if args[i] == '--params-file']
    for where in filter(None, map(params_file_problem, files)):
        return f'{text} ({where})'
    return text


def _parameter_entries(node: yaml.Node) -> Iterator[Tuple[yaml.ScalarNode, yaml.Node]]:
    """Yield the ``(key, value)`` nodes under every ``ros__parameters`` of a document."""
    if isinstance(node, yaml.MappingNode):
        for key, value in node.value:
            if getattr(key, 'value', None) == 'ros__parameters' and isinstance(
                    value, yaml.MappingNode):
                yield from value.value
            else:
                yield from _parameter_entries(value)


def params_file_problem(path: str) -> Optional[str]:
    """
    Find the line of a params file that YAML cannot read, or whose value the schema refuses.

    For the one start-up error line when rcl cannot parse a params file (a list of mixed
    types, say): the value is judged by :func:`value_problem`, as a set would be.

    Parameters
    ----------
    path : str
        The file given with ``--params-file``.

    Returns
    -------
    str or None
        For example ``'line 3 of bad.yaml: start: [1.0, "a"]'``; ``None`` when the file
        cannot be read or no line is at fault.

    """
    try:
        with open(path, encoding='utf-8', errors='replace') as stream:
            text = stream.read()
        root = yaml.compose(text, Loader=yaml.SafeLoader)
        loader = yaml.SafeLoader('')
        line = next((key.start_mark.line for key, value in _parameter_entries(root)
                     if key.value in SPECS and value_problem(
                         SPECS[key.value],
                         coerce(SPECS[key.value], loader.construct_object(value, True)))),
                    None)
    except OSError:
        return None
    except yaml.MarkedYAMLError as error:
        line = None if error.problem_mark is None else error.problem_mark.line
    except yaml.YAMLError:
        return None
    lines = text.splitlines()
    if line is None or not 0 <= line < len(lines):
        return None
    return f'line {line + 1} of {path}: {lines[line].strip()}'
