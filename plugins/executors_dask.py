"""The ``dask`` campaign executor: a campaign's runs on a Dask cluster, the store written on the client.

A worker shares no disk with the client (SQLite is not shared over a
network), so the campaign sends each job to a worker through
:func:`softlab.engine.campaign.run_job_documents`: the worker runs it into a
scratch store of its own and returns every document of the run; the client,
the one writer, records them in its store (``stores_on_client``). A run
reaches the store whole or not at all, so a worker that dies mid-run leaves
nothing behind: the scheduler sends the job to another worker (up to its
``allowed-failures``; a LocalCluster's nanny restarts the dead worker) and,
past that, the campaign reports the job as failed with Dask's
``KilledWorker`` reason — never a half-recorded or doubly-recorded run.

Scheduler: the ``address`` option, else ``$DASK_SCHEDULER_ADDRESS``, else a
``LocalCluster`` of ``max_workers`` single-threaded worker processes
(dashboard off, logs quiet) that lives as long as the executor. dask and
distributed are imported only inside :meth:`DaskCluster.create` (the
``cluster`` extra). How a lab points it at its cluster: docs/engine.md.
"""

from __future__ import annotations

import os
from concurrent.futures import Executor

from pydantic import BaseModel, ConfigDict, Field

ADDRESS_ENV = "DASK_SCHEDULER_ADDRESS"


class DaskExecutor(Executor):
    """A ``concurrent.futures.Executor`` over a Dask client (``Client.get_executor``); closes what it opened."""

    shares_memory = False
    stores_on_client = True  # the campaign returns documents from the workers and writes them here

    def __init__(self, client, cluster=None, retries: int = 0):
        self.client = client
        self.cluster = cluster
        # pure=False: two equal jobs (same protocol, seed None) are two runs, not one deduplicated task
        self._ex = client.get_executor(pure=False, retries=retries)

    def submit(self, fn, /, *args, **kwargs):
        return self._ex.submit(fn, *args, **kwargs)

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        try:
            self._ex.shutdown(wait=wait and not cancel_futures)
        finally:
            self.client.close()
            if self.cluster is not None:
                self.cluster.close()


class DaskCluster:
    name = "dask"
    summary = "a Dask cluster ($DASK_SCHEDULER_ADDRESS, or a LocalCluster); the store is written on the client"

    class Options(BaseModel):
        model_config = ConfigDict(extra="forbid")

        address: str | None = Field(None, description="scheduler address, e.g. tcp://10.0.0.5:8786 "
                                                       "(default: $DASK_SCHEDULER_ADDRESS, else a LocalCluster)")
        retries: int = Field(0, ge=0, le=10, description="reruns of a job that raised (a dead worker's jobs "
                                                          "are rescheduled anyway, up to allowed_failures)")
        allowed_failures: int = Field(3, ge=0, le=20, description="LocalCluster only: workers a job may kill "
                                                                   "before it is reported failed")
        timeout_s: float = Field(30.0, gt=0, le=3600, description="s, to connect to the scheduler")

    @classmethod
    def create(cls, max_workers=None, **options):
        from softlab.errors import SoftlabError

        try:
            opts = cls.Options(**options)
        except Exception as exc:  # pydantic's message names the option
            raise SoftlabError(f"dask executor: {exc}") from None
        try:
            import dask
            from distributed import Client, LocalCluster
        except ImportError:
            raise SoftlabError("the dask executor needs dask and distributed",
                               hint="pip install 'softlab[cluster]' on the client and on every worker") from None
        address = opts.address or os.environ.get(ADDRESS_ENV) or None
        if address:
            try:
                client = Client(address, timeout=opts.timeout_s)
            except (OSError, TimeoutError) as exc:
                raise SoftlabError(f"cannot reach the Dask scheduler at {address}: {exc}",
                                   hint=f"check the address (option or ${ADDRESS_ENV}) and that the scheduler's "
                                        "port is open from this machine") from None
            return DaskExecutor(client, retries=opts.retries)
        import logging

        with dask.config.set({"distributed.scheduler.allowed-failures": opts.allowed_failures}):
            # dashboard off; the scheduler's HTTP routes on a free port (its default 8787 may be taken)
            cluster = LocalCluster(n_workers=int(max_workers or os.cpu_count() or 1), threads_per_worker=1,
                                   processes=True, dashboard_address=":0", scheduler_kwargs={"dashboard": False},
                                   silence_logs=logging.ERROR)
        try:
            client = Client(cluster)
        except BaseException:
            cluster.close()
            raise
        return DaskExecutor(client, cluster, retries=opts.retries)
