"""Built-in campaign executors: inprocess (one after the other), thread, process (spawn pool), dask (executors_dask).

An executor plugin class has ``name``, ``summary`` and ``create(max_workers)``
returning a ``concurrent.futures.Executor``. Set ``shares_memory = True`` on
the executor object when jobs run in this process (they then share the
caller's plugin manager); process-based executors' workers load plugins
from the environment (entry points, ``SOFTLAB_EXTRA_PLUGINS``).
"""

from __future__ import annotations

from concurrent.futures import Executor, Future

from softlab.hookspecs import hookimpl


class SerialExecutor(Executor):
    """Runs each job at submit, in the caller's thread: simplest to debug, deterministic order."""

    shares_memory = True

    def submit(self, fn, /, *args, **kwargs):
        f: Future = Future()
        try:
            f.set_result(fn(*args, **kwargs))
        except BaseException as exc:
            f.set_exception(exc)
        return f


class InProcess:
    name = "inprocess"
    summary = "runs the jobs one after the other in this process"

    @classmethod
    def create(cls, max_workers=None):
        return SerialExecutor()


class Threads:
    name = "thread"
    summary = "a thread pool in this process (each engine has its own thread anyway)"

    @classmethod
    def create(cls, max_workers=None):
        from concurrent.futures import ThreadPoolExecutor

        ex = ThreadPoolExecutor(max_workers=max_workers)
        ex.shares_memory = True
        return ex


class Processes:
    name = "process"
    summary = "a process pool (spawn context): one engine per worker process"

    @classmethod
    def create(cls, max_workers=None):
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        # spawn, not fork: forking a process with live threads (engines, flushers) is unsafe
        return ProcessPoolExecutor(max_workers=max_workers, mp_context=multiprocessing.get_context("spawn"))


@hookimpl
def register_executors(register):
    register(InProcess)
    register(Threads)
    register(Processes)
    from softlab_plugins.executors_dask import DaskCluster  # dask itself is imported only by create()

    register(DaskCluster)
