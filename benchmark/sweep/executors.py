"""Where the sweep's tasks run: local processes or a Dask distributed cluster.

Both executors have the same interface: ``run(tasks, options)`` is a generator of
``(task, outcomes | None, failure message | None)``, ``describe()`` a dict for
``summary.json`` and ``close()`` stops every worker. Each task is evaluated by the executor's
``evaluate`` function, :func:`benchmark.sweep.worker.evaluate_task` unless another function of
the same signature is injected (the tests inject one that kills its worker).

A worker process that dies (segfault, ``os._exit``, SIGKILL) fails every task in flight on its
pool; those cases are retried once each, alone in a one-process pool, so the blame is exact,
and a case that kills its process again is reported as a failure ("died twice"). With Dask, a
worker death is retried by the scheduler up to its ``allowed-failures`` (0 for
``--dask local``) and then once more by the sweep.
"""

from __future__ import annotations

import dataclasses
import os
from collections import deque

from ..errors import InputError, exception_text
from . import worker

__all__ = ["Task", "LocalExecutor", "DaskExecutor", "core_count", "DIED_TWICE"]

DIED_TWICE = "worker process died twice (retried once)"


@dataclasses.dataclass
class Task:
    """A unit of work: ``items`` is a list of ``(index, Case)``; ``attempt`` 0, or 1 on retry."""

    items: list
    attempt: int = 0


def core_count() -> int:
    """Cores this process may run on (its affinity mask), at least 1."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover
        return os.cpu_count() or 1


class LocalExecutor:
    """A ProcessPoolExecutor of ``workers`` processes, plus a one-process pool for retries.

    Parameters
    ----------
    workers : int, optional
        Worker processes; default the usable core count (fork context; workers ignore SIGINT
        and die with the sweep process).
    evaluate : callable, optional
        ``evaluate(items, options) -> outcomes`` run in the workers; default
        :func:`benchmark.sweep.worker.evaluate_task`.
    """

    def __init__(self, workers=None, evaluate=None):
        self.workers = max(1, int(workers or core_count()))
        self.evaluate = evaluate or worker.evaluate_task
        self._pools = []

    def describe(self):
        return {"executor": "local", "workers": self.workers}

    def _pool(self, n):
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        pool = ProcessPoolExecutor(n, mp_context=multiprocessing.get_context("fork"),
                                   initializer=worker.ignore_sigint)
        self._pools.append(pool)
        return pool

    def _drop(self, pool):
        self._kill(pool)
        if pool in self._pools:
            self._pools.remove(pool)

    @staticmethod
    def _kill(pool):
        for proc in list((getattr(pool, "_processes", None) or {}).values()):
            try:
                proc.kill()
            except (OSError, AttributeError):
                pass
        pool.shutdown(wait=False, cancel_futures=True)

    def close(self):
        for pool in self._pools:
            self._kill(pool)
        self._pools = []

    def run(self, tasks, options):
        from concurrent.futures import FIRST_COMPLETED, wait
        from concurrent.futures.process import BrokenProcessPool

        pending, retry = deque(tasks), deque()
        main = solo = None
        inflight = {}  # future -> (task, pool)
        window = 2 * self.workers
        try:
            while pending or retry or inflight:
                if main is None and pending:
                    main = self._pool(self.workers)
                while pending and sum(p is main for _, p in inflight.values()) < window:
                    task = pending.popleft()
                    fut = main.submit(self.evaluate, task.items, options)
                    inflight[fut] = (task, main)
                if retry and not any(p is solo for _, p in inflight.values()):
                    if solo is None:
                        solo = self._pool(1)
                    task = retry.popleft()
                    fut = solo.submit(self.evaluate, task.items, options)
                    inflight[fut] = (task, solo)
                done, _ = wait(list(inflight), return_when=FIRST_COMPLETED)
                for fut in done:
                    task, pool = inflight.pop(fut)
                    try:
                        outcomes = fut.result()
                    except BrokenProcessPool:
                        if task.attempt == 0:
                            retry.extend(Task([item], 1) for item in task.items)
                        else:
                            yield task, None, DIED_TWICE
                        if pool is main:
                            main = None
                        elif pool is solo:
                            solo = None
                        if not any(p is pool for _, p in inflight.values()):
                            self._drop(pool)
                        continue
                    except Exception as exc:  # noqa: BLE001 - e.g. an unpicklable result
                        yield task, None, exception_text(exc)
                        continue
                    yield task, outcomes, None
        finally:
            self.close()


class DaskExecutor:
    """Tasks on a Dask distributed cluster.

    Parameters
    ----------
    address : str, optional
        ``tcp://host:port`` of a scheduler, or ``"local"`` to start a LocalCluster of
        ``workers`` single-threaded processes.
    workers : int, optional
        Processes of the LocalCluster (default the usable core count).
    client : distributed.Client, optional
        An existing client to use instead of ``address`` (not closed by :meth:`close`).
    evaluate : callable, optional
        As for :class:`LocalExecutor`.
    """

    def __init__(self, address=None, workers=None, client=None, evaluate=None):
        self.address, self.workers, self._client = address, workers, client
        self.evaluate = evaluate or worker.evaluate_task
        self._own = []

    def describe(self):
        return {"executor": "dask", "address": self.address or "client"}

    def _connect(self):
        import dask
        from distributed import Client, LocalCluster

        if self._client is not None:
            return self._client
        if self.address == "local":
            with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
                cluster = LocalCluster(n_workers=max(1, int(self.workers or core_count())),
                                       threads_per_worker=1, processes=True,
                                       dashboard_address=None)
                client = Client(cluster)
            self._own += [client, cluster]
        else:
            try:
                client = Client(self.address, timeout=30)
            except (OSError, TimeoutError, ValueError) as exc:
                raise InputError(f"cannot connect to the Dask scheduler: {exc}",
                                 field="--dask") from None
            self._own.append(client)
        return client

    def close(self):
        for obj in reversed(self._own):
            try:
                obj.close()
            except Exception:  # noqa: BLE001 - best effort at shutdown
                pass
        self._own = []

    def run(self, tasks, options):
        from distributed import as_completed
        from distributed.scheduler import KilledWorker

        client = self._connect()
        futures = {}  # key -> (future, task)

        def submit(task):
            fut = client.submit(self.evaluate, task.items, options, pure=False)
            futures[fut.key] = (fut, task)
            return fut

        try:
            queue = as_completed([submit(task) for task in tasks])
            for fut in queue:
                _, task = futures.pop(fut.key)
                try:
                    outcomes = fut.result()
                except KilledWorker:
                    if task.attempt == 0:
                        for item in task.items:
                            queue.add(submit(Task([item], 1)))
                    else:
                        yield task, None, DIED_TWICE
                    continue
                except Exception as exc:  # noqa: BLE001
                    yield task, None, exception_text(exc)
                    continue
                yield task, outcomes, None
        finally:
            for fut, _ in futures.values():
                fut.cancel()
            self.close()
