"""
Plans off the executor: the :class:`PlanWorker` thread.

Nav2's planner server computes paths outside the callbacks that ask for them; so does this
node. Every callback that wants a plan (a goal, a replan on the period timer, an obstacle
change, a map made ready, a parameter set, the ``plan`` service) only takes what the plan
reads (on the executor, so nothing changes under it) and posts a job here; one thread runs
the jobs one at a time, so that no callback waits for a plan, whatever it costs.

* **The newest answer of the active goal wins.** One goal job waits at a time: a job posted
  while another waits replaces it (a goal job keeps its ``goal`` trigger when a replan of
  the same goal replaces it, :meth:`Job.superseding`); the job that runs is finished.
* **Service calls are served in order.** Each ``plan`` request is a job of its own, queued;
  jobs run in the order they were posted.
* **Failures are not lost.** An exception of a job is counted (:attr:`PlanWorker.failures`),
  handed to the job (:meth:`Job.fail`: a service call's future raises it in its callback) or
  kept for the executor (:meth:`PlanWorker.take_errors`, which the node raises in a callback,
  so that a spinning test sees it as it sees any callback's exception).
* **Waking the node.** After each job the worker calls ``wake`` (a guard condition's
  ``trigger``, which is thread-safe), so that the executor serves what the job finished.

The core is Python and numpy and reads only the job's inputs; the interpreter switches
between its threads while a plan runs (every 5 ms by default, and whenever numpy releases
the GIL), so the executor keeps being served, each callback a few ms slower than on an idle
node.
"""

from __future__ import annotations

from collections import deque
import itertools
import threading
from typing import Callable, Deque, List, Optional, Protocol, Tuple

JOIN_TIMEOUT = 1.0
"""Longest wait in s for a plan in progress when the worker is closed (it publishes nothing
once closed, and the thread is a daemon: a longer plan does not hold the process up)."""

HANDOVER_S = 0.01
"""How long in s a callback that posts a job waits for it (:meth:`PlanWorker.post_goal`)."""


class Job(Protocol):
    """A unit of work of the worker."""

    def run(self) -> None:
        """Do the work (on the worker thread)."""

    def fail(self, error: BaseException) -> bool:
        """Take a failure of :meth:`run`; return whether it was handed on (else kept)."""

    def superseding(self, pending: Optional['Job']) -> 'Job':
        """Return the job to wait in place of ``pending`` (a goal job only)."""


class PlanWorker:
    """
    The thread that runs the node's plans, the newest goal job at a time.

    Parameters
    ----------
    wake : callable
        Called from the worker thread after each job (the node's guard condition's
        ``trigger``).

    """

    def __init__(self, wake: Callable[[], None]) -> None:
        self._wake = wake
        self._lock = threading.Condition()
        self._order = itertools.count()
        self._goal: Optional[Tuple[int, Job]] = None
        self._calls: Deque[Tuple[int, Job]] = deque()
        self._working = False
        self._closed = False
        self._errors: List[BaseException] = []
        self.failures = 0
        """Jobs that raised, since the start."""
        self._thread = threading.Thread(target=self._run, name='apf_dwa_plan_worker',
                                        daemon=True)
        self._thread.start()

    @property
    def busy(self) -> bool:
        """Whether a job waits or runs."""
        with self._lock:
            return self._working or self._goal is not None or bool(self._calls)

    def post_goal(self, job: Job, wait: float = HANDOVER_S) -> None:
        """
        Post the answer of the active goal (it replaces a waiting one); wait for it a while.

        Parameters
        ----------
        job : Job
            The answer.
        wait : float
            Return once no job is left, or after ``wait`` s. Waiting gives the worker the
            interpreter at once: a short plan (circles, small maps) is answered before the
            callback returns, instead of after the executor's own work between two callbacks
            (about 0.5-1 ms of Python in rclpy, during which the worker would wait for the
            GIL); a longer one goes on while the executor serves other callbacks.

        """
        with self._lock:
            pending = self._goal[1] if self._goal is not None else None
            self._goal = (next(self._order), job.superseding(pending))
            self._lock.notify()
        self.wait_idle(wait)

    def post_call(self, job: Job, wait: float = HANDOVER_S) -> None:
        """Queue a service call; wait for the queue to empty up to ``wait`` s (as above)."""
        with self._lock:
            self._calls.append((next(self._order), job))
            self._lock.notify()
        self.wait_idle(wait)

    def wait_idle(self, timeout: float) -> bool:
        """Wait until no job waits or runs, up to ``timeout`` s; return whether idle."""
        with self._lock:
            return self._lock.wait_for(
                lambda: self._closed or not (self._working or self._goal or self._calls),
                timeout)

    def refresh(self, renew: Callable[[Job], Job]) -> None:
        """Replace every waiting job by ``renew(job)`` (new inputs after a parameter set)."""
        with self._lock:
            if self._goal is not None:
                self._goal = (self._goal[0], renew(self._goal[1]))
            self._calls = deque((order, renew(job)) for order, job in self._calls)

    def take_errors(self) -> List[BaseException]:
        """Return the failures kept for the executor since the last call."""
        with self._lock:
            errors, self._errors = self._errors, []
        return errors

    def close(self, timeout: float = JOIN_TIMEOUT) -> None:
        """Drop the waiting jobs, stop the thread and wait for a job in progress."""
        with self._lock:
            self._closed = True
            self._goal = None
            self._calls.clear()
            self._lock.notify()
        if self._thread is not threading.current_thread():
            self._thread.join(timeout)

    def _next(self) -> Optional[Job]:
        """Wait for the job posted first (None once closed)."""
        with self._lock:
            while not self._closed and self._goal is None and not self._calls:
                self._lock.wait()
            if self._closed:
                return None
            if self._calls and (self._goal is None or self._calls[0][0] < self._goal[0]):
                job = self._calls.popleft()[1]
            else:
                assert self._goal is not None
                job, self._goal = self._goal[1], None
            self._working = True
            return job

    def _run(self) -> None:
        """Run the jobs until closed; wake the node after each."""
        while True:
            job = self._next()
            if job is None:
                return
            try:
                job.run()
            except Exception as error:  # a bug must not end the thread: hand it on
                with self._lock:
                    self.failures += 1
                try:
                    kept = not job.fail(error)
                except Exception:
                    kept = True
                if kept:
                    with self._lock:
                        self._errors.append(error)
            with self._lock:
                self._working = False
                closed = self._closed
                self._lock.notify_all()          # wait_idle
            if not closed:
                self._wake()
