"""Executor plugins: run independent jobs (episodes) and yield results as they finish.

- ``local``: a process pool over the cores (``spawn`` start method by default, so workers
  never inherit a parent's GL/Drake state). A worker that dies (segfault, OOM kill) breaks the
  pool: the jobs that were in flight are rerun one at a time in a fresh single-worker pool,
  and a job that kills its worker alone ``max_crashes`` times is reported as failed
  (:class:`WorkerDied`); the other jobs are unaffected. Workers exit when their parent dies, so
  a killed sweep leaves no orphans burning the cores. A worker whose job asked for it
  (:func:`retire_worker`: a timeout or an abort may have left its state broken) is replaced:
  the jobs it is handed afterwards come back unrun and go to a fresh pool.
- ``ray``: Ray tasks, on an existing cluster (``address``) or a local instance started with
  ``num_cpus`` workers: a pool of worker actors, one job each at a time. An actor that
  retired is killed and replaced; one whose process died is replaced and its job rerun, and
  failed (:class:`WorkerDied`) after ``max_crashes`` deaths.

``map_unordered(fn, jobs)`` yields ``(job, result_or_exception)`` in completion order; ``fn``
must be a picklable module-level function and jobs plain data. An exception a job raises
(any ``BaseException``, ``SystemExit`` included) is its result, never the sweep's end.
"""

from __future__ import annotations

import os
import threading
import time
from typing import Literal

from pydantic import Field

from bctoolkit.core.config import PluginConfig
from bctoolkit.core.errors import NotAvailableError
from bctoolkit.core.interfaces import Executor
from bctoolkit.core.registry import preload_builtin, register

__all__ = ["LocalExecutor", "RayExecutor", "WorkerDied", "default_workers",
           "retire_worker", "in_worker"]


class WorkerDied(RuntimeError):
    """The worker process running a job died (signal, segfault, out of memory)."""


_RETIRED = False  # this worker process must not run another job
_IN_WORKER = False  # this process runs jobs for a sweep in another process (pool or Ray)


def in_worker() -> bool:
    """Whether this process is an executor's worker, not the sweep's own (where a
    KeyboardInterrupt is the user's Ctrl-C)."""
    return _IN_WORKER


def retire_worker() -> None:
    """Ask for the calling worker process to be replaced after its current job (its state may
    be broken: a timeout fired somewhere inside, or an abort was caught)."""
    global _RETIRED
    _RETIRED = True


class _Unrun:
    """The result of a job handed to a retired worker: not run, to be submitted again."""


def _call(fn, job, raise_errors: bool = True):
    """Run ``fn(job)`` in a worker: ``(result, retired)``; a retired worker returns
    ``(_Unrun(), True)`` without running. What ``fn`` raises is raised, or with
    ``raise_errors=False`` returned as the result."""
    global _IN_WORKER
    _IN_WORKER = True
    if _RETIRED:
        return _Unrun(), True
    try:
        res = fn(job)
    except BaseException as e:  # noqa: BLE001 - reported to the caller
        if not isinstance(e, Exception):
            retire_worker()  # SystemExit, KeyboardInterrupt, ...: the state is suspect
        if raise_errors:
            raise
        res = e
    return res, _RETIRED


def _outcome(fut):
    """A finished future's ``(result or exception, retired)``; BrokenProcessPool is raised."""
    from concurrent.futures.process import BrokenProcessPool

    exc = fut.exception()
    if isinstance(exc, BrokenProcessPool):
        raise exc
    if exc is not None:
        return exc, not isinstance(exc, Exception)
    return fut.result()


def default_workers() -> int:
    try:
        n = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        n = os.cpu_count() or 1
    return max(1, n)


def _watch_parent(ppid: int, period_s: float = 1.0) -> None:
    def loop():
        while True:
            time.sleep(period_s)
            if os.getppid() != ppid:
                os._exit(3)

    threading.Thread(target=loop, name="bctoolkit-parent-watch", daemon=True).start()


def _worker_init(ppid: int, env: dict[str, str]) -> None:
    import signal

    global _RETIRED
    _RETIRED = False  # a forked worker does not inherit its parent's flag
    os.environ.update(env)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    _watch_parent(ppid)
    preload_builtin()  # imports before the first episode's timer


def _terminate(pool) -> None:
    """Stop a pool now: cancel queued jobs and terminate its workers (in-flight jobs are lost,
    which the results store tolerates)."""
    # the pool's worker processes (a private attribute of the stdlib pool, hence getattr)
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        try:
            p.terminate()
        except Exception:  # noqa: BLE001 - already gone
            pass
    for p in procs:
        p.join(timeout=5)


def _worker_env(threads_per_worker: int) -> dict[str, str]:
    """Environment of every worker: BLAS/OpenMP threads, the non-interactive plot backend."""
    t = str(threads_per_worker)
    env = {k: t for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}
    env["MPLBACKEND"] = "Agg"
    return env


def _top_up(pool, futs: dict, pending, fn, jobs, limit: int) -> None:
    """Submit pending jobs until ``limit`` are in flight."""
    while pending and len(futs) < limit:
        i = pending.popleft()
        futs[pool.submit(_call, fn, jobs[i])] = i


@register("executor", "local")
class LocalExecutor(Executor):
    """Process pool over the local cores (default executor)."""

    class Config(PluginConfig):
        kind: Literal["local"] = "local"
        workers: int = Field(0, ge=0, description="parallel processes; 0 = all cores")
        start_method: Literal["spawn", "forkserver", "fork", "inline"] = Field(
            "spawn", description="'inline' runs jobs one by one in this process (debugging)")
        threads_per_worker: int = Field(1, ge=1, description="OMP/BLAS threads in each worker")
        max_crashes: int = Field(
            1, ge=1,
            description="times a job may kill its worker when run alone before it is failed")

    def __init__(self, cfg: Config | None = None):
        self.cfg = cfg if cfg is not None else self.Config()

    @property
    def workers(self) -> int:
        return self.cfg.workers or default_workers()

    def map_unordered(self, fn, jobs):
        jobs = list(jobs)
        if not jobs:
            return
        if self.cfg.start_method == "inline":
            for job in jobs:
                try:
                    res = fn(job)
                except KeyboardInterrupt:  # Ctrl-C of this (the sweep's) process
                    raise
                except BaseException as e:  # noqa: BLE001 - SystemExit too: reported
                    res = e
                yield job, res
            return
        yield from self._pool_map(fn, jobs)

    def _pool(self, n, ctx, env):
        """A process pool of ``n`` workers, each started by :func:`_worker_init`."""
        from concurrent.futures import ProcessPoolExecutor

        return ProcessPoolExecutor(max_workers=n, mp_context=ctx, initializer=_worker_init,
                                   initargs=(os.getpid(), env))

    def _pool_map(self, fn, jobs):
        """Pool rounds over the pending jobs; the jobs in flight when a worker died (suspects)
        are rerun one at a time, and failed after ``max_crashes`` deaths of their own."""
        import multiprocessing as mp
        from collections import deque

        ctx = mp.get_context(self.cfg.start_method)
        env = _worker_env(self.cfg.threads_per_worker)
        pending = deque(range(len(jobs)))
        suspects: deque[int] = deque()  # in flight when a worker died: rerun one by one
        crashes = [0] * len(jobs)
        while pending or suspects:
            if not suspects:
                yield from self._pool_round(fn, jobs, pending, suspects, ctx, env)
                continue
            i = suspects.popleft()
            res, died = self._run_alone(fn, jobs[i], ctx, env)
            if died:
                crashes[i] += 1
                if crashes[i] < self.cfg.max_crashes:
                    suspects.append(i)
                    continue
                res = WorkerDied(f"the worker process died while running this job alone "
                                 f"({crashes[i]} times)")
            yield jobs[i], res

    def _run_alone(self, fn, job, ctx, env):
        """One job in a fresh single-worker pool: (result or exception, whether the worker
        died)."""
        from concurrent.futures import wait
        from concurrent.futures.process import BrokenProcessPool

        pool = self._pool(1, ctx, env)
        try:
            fut = pool.submit(_call, fn, job)
            wait([fut])
        except BaseException:  # Ctrl-C, or the consumer stopped iterating
            _terminate(pool)
            raise
        try:
            (res, _), died = _outcome(fut), False
        except BrokenProcessPool:
            res, died = None, True
        _terminate(pool)  # the worker is not reused
        return res, died

    def _pool_round(self, fn, jobs, pending, suspects, ctx, env):
        """One pool over the pending jobs, yielding (job, result) until they are done, a
        worker dies or a worker retires. After a death the finished results are yielded and
        the jobs in flight are moved to ``suspects``; after a retirement no more jobs are
        submitted, the ones in flight finish, and those the retired worker hands back unrun
        return to ``pending`` for the next pool."""
        from concurrent.futures import FIRST_COMPLETED, wait
        from concurrent.futures.process import BrokenProcessPool

        n = min(self.workers, len(pending))
        pool = self._pool(n, ctx, env)
        futs: dict = {}
        broken = retiring = False
        try:
            # at most 2 jobs per worker queued: a worker death then touches few jobs
            _top_up(pool, futs, pending, fn, jobs, 2 * n)
            while futs:
                done, _ = wait(list(futs), return_when=FIRST_COMPLETED)
                for fut in done:
                    i = futs.pop(fut)
                    try:
                        res, retired = _outcome(fut)
                    except BrokenProcessPool:
                        broken = True
                        suspects.append(i)
                        continue
                    retiring |= retired
                    if isinstance(res, _Unrun):
                        pending.appendleft(i)
                        continue
                    yield jobs[i], res
                if broken:
                    yield from _salvage(futs, jobs, suspects)
                    break
                if not retiring:
                    _top_up(pool, futs, pending, fn, jobs, 2 * n)
        except BaseException:  # Ctrl-C, or the consumer stopped iterating
            _terminate(pool)
            raise
        if retiring:
            _terminate(pool)
        else:
            pool.shutdown(wait=not broken, cancel_futures=True)


def _salvage(futs: dict, jobs, suspects):
    """After a worker death: yield the jobs that finished cleanly, queue the rest as suspects."""
    for fut, i in list(futs.items()):
        if fut.done() and not fut.cancelled() and fut.exception() is None:
            res, _ = fut.result()
            if not isinstance(res, _Unrun):
                yield jobs[i], res
                continue
        suspects.append(i)
    futs.clear()


@register("executor", "ray")
class RayExecutor(Executor):
    """Ray actors (one worker process each) on a cluster (``address``) or a local instance."""

    class Config(PluginConfig):
        kind: Literal["ray"] = "ray"
        address: str | None = Field(
            None, description="cluster to join (ray://host:10001 or 'auto'); "
                              "None = start a local instance")
        num_cpus: int = Field(0, ge=0, description="CPUs of a local instance; 0 = all cores")
        cpus_per_job: float = Field(1.0, gt=0)
        max_in_flight: int = Field(
            0, ge=0, description="jobs run at once (worker actors); 0 = cluster CPUs / "
                                 "cpus_per_job")
        max_crashes: int = Field(
            2, ge=1, description="times a job may kill its worker before it is failed")
        shutdown: bool = Field(True, description="shut a local instance down when the sweep ends")

    def __init__(self, cfg: Config | None = None):
        self.cfg = cfg if cfg is not None else self.Config()

    def map_unordered(self, fn, jobs):
        try:
            import ray
        except ImportError as e:  # pragma: no cover - ray is in the 'dist' extra
            raise NotAvailableError(
                "the ray executor needs Ray: pip install 'bctoolkit[dist]'") from e
        jobs = list(jobs)
        if not jobs:
            return
        started = False
        if not ray.is_initialized():
            env = {"env_vars": {"OMP_NUM_THREADS": "1", "MPLBACKEND": "Agg"}}
            if self.cfg.address:
                ray.init(address=self.cfg.address, runtime_env=env, log_to_driver=False)
            else:
                ray.init(num_cpus=self.cfg.num_cpus or default_workers(), include_dashboard=False,
                         runtime_env=env, log_to_driver=False)
                started = True
        try:
            yield from self._actor_map(ray, fn, jobs)
        finally:
            if started and self.cfg.shutdown:
                ray.shutdown()

    def _actor_map(self, ray, fn, jobs):
        """Jobs on a pool of worker actors, one job each at a time; an actor that died or
        retired is replaced by a fresh one (its job is rerun up to ``max_crashes`` deaths)."""
        from collections import deque

        new_actor = ray.remote(num_cpus=self.cfg.cpus_per_job, max_restarts=0)(_RayWorker).remote
        n = self.cfg.max_in_flight or int(ray.cluster_resources().get("CPU", 1)
                                          // self.cfg.cpus_per_job)
        idle = [new_actor() for _ in range(max(1, min(n, len(jobs))))]
        queue, running = deque(range(len(jobs))), {}
        crashes = [0] * len(jobs)
        try:
            while queue or running:
                while queue and idle:
                    i, actor = queue.popleft(), idle.pop()
                    running[actor.run.remote(fn, jobs[i])] = (i, actor)
                (ref,), _ = ray.wait(list(running), num_returns=1)
                i, actor = running.pop(ref)
                res, replace = _ray_result(ray, ref)
                if replace:
                    ray.kill(actor)
                    actor = new_actor()
                idle.append(actor)
                if isinstance(res, WorkerDied):
                    crashes[i] += 1
                    if crashes[i] < self.cfg.max_crashes:
                        queue.append(i)
                        continue
                    res = WorkerDied(f"the worker process died while running this job "
                                     f"({crashes[i]} times): {res}")
                yield jobs[i], res
        finally:
            for actor in idle + [a for _, a in running.values()]:
                ray.kill(actor)


class _RayWorker:
    """A Ray actor running jobs one at a time (its process is replaced when it retires)."""

    def __init__(self):
        preload_builtin()  # imports before the first episode's timer

    def run(self, fn, job):
        return _call(fn, job, raise_errors=False)


def _ray_result(ray, ref):
    """A finished actor call's ``(result or exception, whether to replace the actor)``: a dead
    actor gives WorkerDied; any other Ray failure also replaces the actor."""
    try:
        return ray.get(ref)
    except ray.exceptions.RayTaskError as e:  # raised in the actor (e.g. an unpicklable result)
        return (e.cause if isinstance(e.cause, BaseException) else e), False
    except ray.exceptions.RayActorError as e:  # the actor's process died
        return WorkerDied(str(e).splitlines()[0] if str(e) else type(e).__name__), True
    except Exception as e:  # noqa: BLE001 - OutOfMemoryError, ...: the actor may be gone
        return e, True
