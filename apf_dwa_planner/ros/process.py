"""
The planner as a child process: :class:`PlannerProcess`, part of :mod:`~.client`.

The executable is found as ``ros2 run apf_dwa_planner planner`` finds it
(:func:`planner_command`); its stdout and stderr go to files, and every wait is bounded.
"""

from __future__ import annotations

import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile
import time
from types import TracebackType
from typing import IO, List, Mapping, Optional, Sequence, Tuple, Type
import uuid

PACKAGE = 'apf_dwa_planner'
EXECUTABLE = 'planner'
SOURCE_COMMAND = ['-m', 'apf_dwa_planner.ros.node']
"""Arguments of ``python`` that run the planner from the package itself."""


def planner_command() -> List[str]:
    """
    Return the command that starts the planner, found as ``ros2 run`` would.

    Returns
    -------
    list of str
        ``<prefix>/lib/apf_dwa_planner/planner`` of the install prefix the ament index
        (``AMENT_PREFIX_PATH``) names; else that file under this interpreter's prefix, or
        the console script ``planner`` beside this interpreter (the venv's ``bin``); else
        ``python -m apf_dwa_planner.ros.node``.

    """
    candidates = []
    try:
        from ament_index_python.packages import get_package_prefix
        candidates.append(Path(get_package_prefix(PACKAGE)) / 'lib' / PACKAGE / EXECUTABLE)
    except (ImportError, LookupError, OSError, ValueError):
        pass  # not installed through colcon, or no ament index at all
    candidates += [Path(sys.prefix) / 'lib' / PACKAGE / EXECUTABLE,
                   Path(sys.executable).parent / EXECUTABLE]
    for path in candidates:
        if path.is_file() and os.access(path, os.X_OK):
            return [str(path)]
    return [sys.executable, *SOURCE_COMMAND]


class PlannerExited(RuntimeError):
    """The planner process ended while a client waited for it."""


class PlannerProcess:
    """
    The planner as a child process, its stdout and stderr in files; a context manager.

    Parameters
    ----------
    *ros_args : str
        Arguments after ``--ros-args`` (``'--params-file', path``, ``'-p', 'k_att:=4.0'``).
    domain : int, optional
        ``ROS_DOMAIN_ID`` of the child; inherited when omitted.
    workdir : pathlib.Path, optional
        Working folder of the child and folder of its output files; a temporary folder
        (removed on leaving the context) when omitted, and the child then runs in the
        caller's working folder.
    command : sequence of str, optional
        The executable and its leading arguments; :func:`planner_command` by default.
    log : pathlib.Path, optional
        One file for stdout and stderr together instead of two files in ``workdir``.
    env : mapping of str to str, optional
        Further environment variables of the child.

    """

    def __init__(self, *ros_args: str, domain: Optional[int] = None,
                 workdir: Optional[Path] = None, command: Optional[Sequence[str]] = None,
                 log: Optional[Path] = None, env: Optional[Mapping[str, str]] = None) -> None:
        self._tmp: Optional[tempfile.TemporaryDirectory[str]] = None
        if workdir is None:
            self._tmp = tempfile.TemporaryDirectory(prefix='apf_dwa_planner_')
        folder = Path(self._tmp.name) if self._tmp is not None else Path(workdir or '.')
        child_env = dict(os.environ, PYTHONUNBUFFERED='1', RCUTILS_COLORIZED_OUTPUT='0')
        child_env.update(env or {})
        if domain is not None:
            child_env['ROS_DOMAIN_ID'] = str(domain)
        base = list(command) if command is not None else planner_command()
        if base[1:] == SOURCE_COMMAND:
            # Run from a source tree: the child imports the package this process imported.
            source = str(Path(__file__).resolve().parents[2])
            child_env['PYTHONPATH'] = os.pathsep.join(
                p for p in (source, child_env.get('PYTHONPATH', '')) if p)
        self.command: List[str] = base + (['--ros-args', *ros_args] if ros_args else [])
        tag = uuid.uuid4().hex[:8]
        self.paths: Tuple[Path, ...] = (
            (log,) if log is not None
            else (folder / f'planner-{tag}.out', folder / f'planner-{tag}.err'))
        self._output: Optional[str] = None
        streams: List[IO[bytes]] = [open(p, 'wb') for p in self.paths]
        try:
            self._proc = subprocess.Popen(
                self.command, env=child_env, stdin=subprocess.DEVNULL, stdout=streams[0],
                stderr=streams[-1] if len(streams) > 1 else subprocess.STDOUT,
                cwd=None if workdir is None else str(workdir))
        finally:
            for stream in streams:
                stream.close()

    def __enter__(self) -> 'PlannerProcess':
        """Return the process."""
        return self

    def __exit__(self, kind: Optional[Type[BaseException]], error: Optional[BaseException],
                 trace: Optional[TracebackType]) -> None:
        """Stop the child (SIGINT, then kill) and remove a temporary folder."""
        self.close()

    @property
    def pid(self) -> int:
        """Process id of the child."""
        return self._proc.pid

    def poll(self) -> Optional[int]:
        """Return the exit code, or ``None`` while the child runs."""
        return self._proc.poll()

    def wait(self, timeout: float) -> int:
        """Wait at most ``timeout`` s for the exit; return the code (else ``TimeoutExpired``)."""
        return self._proc.wait(timeout=timeout)

    def output(self) -> str:
        """Return everything the child wrote so far (stdout, then stderr)."""
        if self._output is not None:
            return self._output
        return ''.join(p.read_text(encoding='utf-8', errors='replace')
                       for p in self.paths if p.exists())

    def wait_for_output(self, text: str, timeout: float) -> bool:
        """
        Wait until the child's output contains ``text``.

        Parameters
        ----------
        text : str
            What to wait for, for example ``'ready:'`` (the node's start-up line).
        timeout : float
            Longest wait in s.

        Returns
        -------
        bool
            Whether it appeared; false when the child exited or the time ran out first.

        """
        deadline = time.monotonic() + timeout
        while text not in self.output():
            if self.poll() is not None or time.monotonic() >= deadline:
                return text in self.output()
            time.sleep(0.02)
        return True

    def stop(self, signum: int = signal.SIGINT, timeout: float = 10.0) -> Tuple[int, str]:
        """
        Send ``signum`` (when the child runs), wait for the exit, kill it after ``timeout``.

        Parameters
        ----------
        signum : int
            The signal: SIGINT as Ctrl-C sends it, or SIGTERM.
        timeout : float
            Longest wait in s before the child is killed.

        Returns
        -------
        tuple of (int, str)
            The exit code (negative: the signal that killed it) and the output.

        """
        if self._proc.poll() is None:
            self._proc.send_signal(signum)
            try:
                self._proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.kill()
        return self._proc.wait(timeout=timeout), self.output()

    def kill(self) -> None:
        """Kill the child (SIGKILL) if it runs, and reap it."""
        if self._proc.poll() is None:
            self._proc.kill()
        self._proc.wait(timeout=10.0)

    def close(self) -> None:
        """:meth:`stop` the child, keep its output, remove a temporary folder."""
        self.stop()
        if self._tmp is not None:
            self._output = self.output()
            self._tmp.cleanup()
            self._tmp = None
