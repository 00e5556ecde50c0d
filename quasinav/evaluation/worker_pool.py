"""Run jobs in forked worker processes, at most ``workers`` at a time, each under a wall-clock limit.

Every job gets its own process (``fork``: the job function, closures included, needs no pickling), so a job
that crashes (killed, segfault, an exception) or hangs past ``timeout_s`` (terminated, then killed) loses only
itself: :func:`run_jobs` goes on with the others and returns why each failed job failed. Jobs report their
results through files they write themselves. With ``workers=1`` the jobs run in this process, one after another,
without isolation or time limit.

Example:
    >>> import os
    >>> def job(k):
    ...     if k == 2:
    ...         os._exit(3)  # a worker dying without a word
    >>> done = []
    >>> run_jobs(job, [0, 1, 2], workers=2, timeout_s=60, on_done=done.append)
    {2: 'exit code 3'}
    >>> sorted(done)
    [0, 1]
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import signal
import time
from collections.abc import Callable, Hashable, Iterable
from multiprocessing.connection import wait

__all__ = ["run_jobs", "BackgroundJob", "exit_reason", "available_cores"]

log = logging.getLogger(__name__)

STOP_GRACE_S = 5.0  # after SIGTERM, how long a timed-out worker may take to exit before SIGKILL


def available_cores() -> int:
    """The cores this process may run on (its CPU affinity: a Slurm allocation, not the whole node)."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def exit_reason(exitcode: int) -> str:
    """Why a process ended, from its ``exitcode`` (negative: the signal that killed it).

    Example:
        >>> exit_reason(-9), exit_reason(1)
        ('killed by SIGKILL', 'exit code 1')
    """
    return f"killed by {signal.Signals(-exitcode).name}" if exitcode < 0 else f"exit code {exitcode}"


def _describe(err: BaseException) -> str:
    return f"{type(err).__name__}: {err}"[:2000]


def _worker(run: Callable, job, report) -> None:
    # SIGTERM must end a worker (the parent's handler, e.g. the training loop's stop flag, would ignore it);
    # Ctrl-C reaches the whole process group: the parent decides, and kills the workers if it stops
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        run(job)
    except BaseException as err:
        log.exception("job %r failed", job)
        report.send(_describe(err))
        raise SystemExit(1) from None


def _failure(process, receive) -> str:
    """What a worker that exited non-zero said before it went, or how it ended."""
    try:
        return receive.recv() if receive.poll() else exit_reason(process.exitcode)
    except EOFError:  # it died without a word
        return exit_reason(process.exitcode)


def _start(context, run: Callable, job) -> tuple:
    """A started worker process running ``run(job)`` and the end of the pipe it reports a failure on."""
    receive, send = context.Pipe(duplex=False)
    process = context.Process(target=_worker, args=(run, job, send), name=f"job-{job}", daemon=True)
    process.start()
    send.close()
    return process, receive


def _stop(process) -> None:
    process.terminate()
    process.join(STOP_GRACE_S)
    if process.is_alive():
        process.kill()
        process.join()


def _run_here(run: Callable, jobs, on_done) -> dict:
    failures = {}
    for job in jobs:
        try:
            run(job)
        except Exception as err:
            log.exception("job %r failed", job)
            failures[job] = _describe(err)
        else:
            on_done(job)
    return failures


def run_jobs(run: Callable[[Hashable], None], jobs: Iterable[Hashable], *, workers: int, timeout_s: float,
             on_done: Callable[[Hashable], None] = lambda job: None) -> dict:
    """Run ``run(job)`` for every job; ``on_done(job)`` after each success (in this process, in finishing order).

    Returns ``{job: reason}`` for the jobs that failed: the exception, ``"exit code N"``, ``"killed by SIGNAME"``
    or ``"timed out after T s"``. Workers still alive when this returns early (an exception in ``on_done``,
    Ctrl-C) are killed.
    """
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    if not timeout_s > 0:
        raise ValueError(f"timeout_s must be > 0, got {timeout_s}")
    if workers == 1:
        return _run_here(run, jobs, on_done)
    context = multiprocessing.get_context("fork")
    pending, running, failures = list(jobs), {}, {}
    try:
        while pending or running:
            while pending and len(running) < workers:
                job = pending.pop(0)
                process, receive = _start(context, run, job)
                running[job] = (process, receive, time.monotonic() + timeout_s)
            first_deadline = min(deadline for _, _, deadline in running.values())
            wait([process.sentinel for process, _, _ in running.values()],
                 timeout=max(0.0, first_deadline - time.monotonic()))
            for job, (process, receive, deadline) in list(running.items()):
                if process.exitcode is None and time.monotonic() < deadline:
                    continue
                if process.exitcode is None:
                    _stop(process)
                    failures[job] = f"timed out after {timeout_s:g} s"
                elif process.exitcode:
                    failures[job] = _failure(process, receive)
                process.join()
                receive.close()
                del running[job]
                if job not in failures:
                    on_done(job)
    finally:
        for process, receive, _ in running.values():
            process.kill()
            process.join()
            receive.close()
    return failures


class BackgroundJob:
    """``run(job)`` in one forked process while this one goes on (a worker like :func:`run_jobs`', without a time
    limit; it cannot start processes of its own). :meth:`wait` joins it.

    Example:
        >>> BackgroundJob(lambda k: None, "quiet").wait() is None
        True
        >>> BackgroundJob(lambda k: 1 / 0, "broken").wait()
        'ZeroDivisionError: division by zero'
    """

    def __init__(self, run: Callable[[Hashable], None], job: Hashable):
        self._process, self._receive = _start(multiprocessing.get_context("fork"), run, job)

    def wait(self) -> str | None:
        """Block until the job ends: ``None`` if it succeeded, else why it failed (as :func:`run_jobs` says it)."""
        self._process.join()
        try:
            return _failure(self._process, self._receive) if self._process.exitcode else None
        finally:
            self._receive.close()
