"""
Child-process helpers of the process tests: the planner as a process, a client watching it.

Not a test module, imported as ``from process_harness import ...`` like :mod:`ros_harness`.
Every wait is bounded by one of the timeouts below.

* :class:`PlannerProcess` (the client's, started in a folder and domain), :func:`probe_in`
  and :func:`watch` (a client watching it), :func:`other_domain`.
* Checks and runs: :func:`cpu_seconds`, :func:`error_lines`, :func:`assert_one_error_line`,
  :func:`run_client`.
"""

import os
from pathlib import Path
import random
import signal
import subprocess
import sys
import uuid

from apf_dwa_planner.ros import client
from apf_dwa_planner.ros.client import PlannerClient

STARTUP_TIMEOUT = 30.0  # s, until a child's interface is discovered
ANSWER_TIMEOUT = 15.0  # s, for one answer of a child
EXIT_TIMEOUT = 15.0  # s, from SIGINT (or a bad start) until a child has exited


def other_domain(session=None):
    """Return a random ROS domain in 1..101 other than ``session`` (default: this run's)."""
    session = int(os.environ['ROS_DOMAIN_ID']) if session is None else session
    return random.SystemRandom().choice([d for d in range(1, 102) if d != session])


def probe_in(domain):
    """
    Give a :class:`PlannerClient` in the ROS domain of the fixture ``domain``; close it after.

    The body of the ``probe`` fixture of the process tests, which declare both fixtures as
    ``domain = pytest.fixture(scope='module', name='domain')(other_domain)`` and
    ``probe = pytest.fixture(name='probe')(probe_in)``. Start it with :func:`watch`.
    """
    name = 'process_probe_' + uuid.uuid4().hex[:8]
    with PlannerClient(domain=domain, node_name=name) as probe:
        yield probe


def watch(client, proc):
    """Let ``client`` watch the planner process ``proc`` and wait until it is discovered."""
    client.process = proc
    assert client.wait_for_planner(STARTUP_TIMEOUT), f'the planner did not come up:\n' \
        f'{proc.output()}'


class PlannerProcess(client.PlannerProcess):
    """
    The client's :class:`~apf_dwa_planner.ros.client.PlannerProcess` as the tests start it.

    Parameters
    ----------
    workdir : pathlib.Path
        Working folder of the child and of its output files.
    domain : int
        ``ROS_DOMAIN_ID`` of the child.
    *ros_args : str
        Arguments after ``--ros-args``.

    """

    def __init__(self, workdir, domain, *ros_args):
        super().__init__(*ros_args, domain=domain, workdir=workdir)

    def finish(self, signum=signal.SIGINT):
        """Send ``signum``, wait for the exit; return the exit code and the output."""
        return self.stop(signum, EXIT_TIMEOUT)

    def interrupt(self, signum=signal.SIGINT):
        """:meth:`finish`; check exit code 0 and no traceback; return the output."""
        code, text = self.finish(signum)
        assert code == 0, text
        assert 'Traceback' not in text, text
        return text


def cpu_seconds(pid):
    """Return the CPU time (user + system) in s a process has used, from /proc."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def error_lines(text):
    """Return the ``[ERROR]`` and ``[FATAL]`` lines of a log."""
    return [ln for ln in text.splitlines() if '[ERROR]' in ln or '[FATAL]' in ln]


def assert_one_error_line(text, words):
    """Check a log: no traceback, exactly one error line, and it names every word."""
    assert 'Traceback' not in text, text
    errors = error_lines(text)
    assert len(errors) == 1, text
    for word in words:
        assert word in errors[0], (word, errors[0])


def run_client(script, domain, timeout):
    """Run a Python client script in ``domain``; return the completed process (text output)."""
    return subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          env=dict(os.environ, ROS_DOMAIN_ID=str(domain)), timeout=timeout)
