"""
Bounded waits and service calls of a client node: the planner's parameter services, ``cancel``.

:class:`ServiceCaller` is the base of :class:`~apf_dwa_planner.ros.client.PlannerClient`:
every wait spins the node's executor for at most its timeout and raises
:class:`TimeoutError` after it, or :class:`~apf_dwa_planner.ros.process.PlannerExited` as
soon as the watched planner process has ended.
"""

from __future__ import annotations

import time
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple

from apf_dwa_planner.ros.conversions import parameter_msg
from apf_dwa_planner.ros.conversions import ParameterInput
from apf_dwa_planner.ros.process import PlannerExited
from apf_dwa_planner.ros.process import PlannerProcess
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterValue
from rcl_interfaces.msg import SetParametersResult
from rcl_interfaces.srv import GetParameters
from rcl_interfaces.srv import ListParameters
from rcl_interfaces.srv import SetParameters
from rcl_interfaces.srv import SetParametersAtomically
from rclpy.client import Client
from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.parameter import parameter_value_to_python
from std_srvs.srv import Trigger

DEFAULT_TIMEOUT = 10.0
"""Default bound in s of one parameter service call."""
SPIN_STEP = 0.01
"""Longest single ``spin_once`` in s inside a wait."""


class ServiceCaller:
    """
    Bounded waits on a node's executor, and clients of the planner's parameter services.

    Parameters
    ----------
    node : rclpy.node.Node
        The client's node (in the planner's namespace).
    executor : rclpy.executors.Executor
        The executor that serves ``node``; the waits spin it.
    planner_name : str
        Node name of the planner: its services are ``<planner_name>/set_parameters``, ...
    process : PlannerProcess, optional
        The planner process to watch while waiting.

    """

    def __init__(self, node: Node, executor: Executor, planner_name: str,
                 process: Optional[PlannerProcess] = None) -> None:
        self.node = node
        self.executor = executor
        self.process = process
        base = f'{planner_name}/'
        self._set_client = node.create_client(SetParameters, base + 'set_parameters')
        self._atomic_client = node.create_client(SetParametersAtomically,
                                                 base + 'set_parameters_atomically')
        self._get_client = node.create_client(GetParameters, base + 'get_parameters')
        self._list_client = node.create_client(ListParameters, base + 'list_parameters')
        self.parameter_clients = (self._set_client, self._atomic_client, self._get_client,
                                  self._list_client)
        self.cancel_client = node.create_client(Trigger, 'cancel')

    def spin_until(self, condition: Callable[[], object], timeout: float,
                   what: str = 'a condition') -> None:
        """
        Spin the executor until ``condition()`` holds.

        Parameters
        ----------
        condition : callable
            Checked before every spin.
        timeout : float
            Longest wait in s.
        what : str
            What is awaited, for the error message.

        Raises
        ------
        TimeoutError
            When ``condition()`` still fails after ``timeout``.
        PlannerExited
            When the watched :attr:`process` ended meanwhile.

        """
        deadline = time.monotonic() + timeout
        while not condition():
            if self.process is not None and self.process.poll() is not None:
                raise PlannerExited(f'the planner exited with code {self.process.poll()} '
                                    f'while waiting for {what}:\n{self.process.output()}')
            left = deadline - time.monotonic()
            if left <= 0.0:
                raise TimeoutError(f'timed out after {timeout:g} s waiting for {what}')
            self.executor.spin_once(timeout_sec=min(SPIN_STEP, left))

    def call(self, client: Client, request: object, timeout: float,
             what: str = 'a service answer') -> Any:
        """
        Call a service and wait for the response.

        Parameters
        ----------
        client : rclpy.client.Client
            One of the node's clients.
        request : object
            The request.
        timeout : float
            Longest wait in s, for the service to appear and to answer.
        what : str
            What is awaited, for the error message.

        Returns
        -------
        object
            The response.

        Raises
        ------
        TimeoutError
            When there is no answer in time (the request is then dropped).

        """
        deadline = time.monotonic() + timeout
        self.spin_until(client.service_is_ready, timeout, f'the service of {what}')
        future = client.call_async(request)
        try:
            self.spin_until(future.done, max(0.0, deadline - time.monotonic()), what)
        except BaseException:
            client.remove_pending_request(future)
            raise
        return future.result()

    def cancel(self, timeout: float = DEFAULT_TIMEOUT) -> Tuple[bool, str]:
        """
        Call the planner's ``cancel`` (``std_srvs/srv/Trigger``): drop the active goal.

        Parameters
        ----------
        timeout : float
            Longest wait in s.

        Returns
        -------
        tuple of (bool, str)
            ``success`` (false when no goal was active) and ``message``.

        """
        response = self.call(self.cancel_client, Trigger.Request(), timeout, 'cancel')
        return bool(response.success), str(response.message)

    def set_parameters(self, timeout: float = DEFAULT_TIMEOUT, *, atomically: bool = False,
                       parameters: Optional[Mapping[str, ParameterInput]] = None,
                       **values: ParameterInput) -> List[SetParametersResult]:
        """
        Set parameters of the planner through its parameter service.

        Parameters
        ----------
        timeout : float
            Longest wait in s. (To set the planner's own parameter ``timeout``, pass it in
            ``parameters``.)
        atomically : bool
            Use ``set_parameters_atomically``: all or nothing, one result.
        parameters : mapping of str to value, optional
            Name -> value, before ``values``.
        **values
            Name -> value; see :func:`parameter_msg` for how values are typed.

        Returns
        -------
        list of rcl_interfaces.msg.SetParametersResult
            One per parameter, or one for an atomic set.

        """
        merged = dict(parameters or {}, **values)
        return self.set_parameter_messages(
            [parameter_msg(name, value) for name, value in merged.items()], timeout,
            atomically)

    def set_parameter_messages(self, messages: Sequence[ParameterMsg],
                               timeout: float = DEFAULT_TIMEOUT,
                               atomically: bool = False) -> List[SetParametersResult]:
        """
        Send ``rcl_interfaces/Parameter`` messages as they are (malformed ones too).

        Parameters
        ----------
        messages : sequence of rcl_interfaces.msg.Parameter
            The parameters.
        timeout : float
            Longest wait in s.
        atomically : bool
            Use ``set_parameters_atomically``.

        Returns
        -------
        list of rcl_interfaces.msg.SetParametersResult
            One per parameter, or one for an atomic set.

        """
        if atomically:
            response = self.call(self._atomic_client,
                                 SetParametersAtomically.Request(parameters=list(messages)),
                                 timeout, 'set_parameters_atomically')
            return [response.result]
        response = self.call(self._set_client,
                             SetParameters.Request(parameters=list(messages)), timeout,
                             'set_parameters')
        return list(response.results)

    def get_parameter_values(self, names: Sequence[str],
                             timeout: float = DEFAULT_TIMEOUT) -> Dict[str, ParameterValue]:
        """Return the ``ParameterValue`` messages of ``names`` (all parameters of the planner)."""
        response = self.call(self._get_client, GetParameters.Request(names=list(names)),
                             timeout, 'get_parameters')
        return dict(zip(names, response.values))

    def get_parameters(self, names: Sequence[str],
                       timeout: float = DEFAULT_TIMEOUT) -> Dict[str, object]:
        """
        Read parameters of the planner.

        Parameters
        ----------
        names : sequence of str
            Parameter names.
        timeout : float
            Longest wait in s.

        Returns
        -------
        dict of str to object
            Name -> Python value (lists for arrays). Every name must be a parameter of
            the planner: rclpy answers no request that holds an unknown one (the wait then
            ends with ``TimeoutError``).

        """
        return {name: parameter_value_to_python(value)
                for name, value in self.get_parameter_values(names, timeout).items()}

    def list_parameters(self, timeout: float = DEFAULT_TIMEOUT) -> List[str]:
        """Return the names of every parameter of the planner, sorted."""
        response = self.call(self._list_client, ListParameters.Request(), timeout,
                             'list_parameters')
        return sorted(response.result.names)
