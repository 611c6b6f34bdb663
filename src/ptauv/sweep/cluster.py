"""Connecting a sweep to Dask: a LocalCluster whose processes import nothing from the working
folder, or a running scheduler checked before anything is written; the workers' environment
checked against this process's; a worker that leaves while chunks are computed reported."""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

from ..jax_config import EnvironmentMismatch, check_environment, environment
from .spec import SweepError

SCHEDULER_TIMEOUT_S = 10.0
"""How long to wait for a Dask scheduler given by address before refusing."""


SCHEMES = ("tcp", "tls", "ws", "wss")
"""The Dask address schemes ptauv checks and connects to (``tcp://HOST:PORT`` the default)."""


def reach_scheduler(address: str, timeout: float = SCHEDULER_TIMEOUT_S) -> tuple[str, int]:
    """(host, port) of a Dask scheduler ``address`` (``[SCHEME://]HOST:PORT``) that accepts a
    connection within ``timeout`` seconds; a malformed or unreachable address is a
    ``ValueError`` whose message names it and says what is allowed."""
    import socket
    from urllib.parse import urlsplit

    text = address.strip()
    scheme, _, rest = text.rpartition("://") if "://" in text else ("tcp", "", text)
    shape = (f"{address}: a Dask scheduler address is [SCHEME://]HOST:PORT (e.g. "
             f"tcp://10.0.0.5:8786; schemes {', '.join(SCHEMES)}; PORT 1-65535)")
    if scheme not in SCHEMES or not rest:
        raise ValueError(shape)
    try:
        parts = urlsplit(f"//{rest}")
        host, port = parts.hostname, parts.port
    except ValueError:
        raise ValueError(shape) from None
    if not host or port is None or not 1 <= port <= 65535 or parts.path not in ("", "/"):
        raise ValueError(shape)
    try:
        with socket.create_connection((host, port), timeout=timeout):
            pass
    except OSError as exc:
        raise ValueError(f"{address}: no Dask scheduler answered at {host}:{port} within "
                         f"{timeout:g} s ({exc.strerror or type(exc).__name__}); check the "
                         "address and that the scheduler runs (`dask scheduler`)") from None
    return host, port


def _pin_worker(worker: Any) -> None:
    """Pin a LocalCluster worker process to core ``name % ncores``: one worker per core (XLA's
    threads otherwise contend across cores)."""
    from ..jax_config import pin_to_one_core

    try:
        index = int(worker.name)
    except (TypeError, ValueError):
        return
    pin_to_one_core(index)


def dask_client(workers: int | None, scheduler: str | None) -> tuple[Any, Callable[[], None]]:
    """(client, close): a client of the scheduler at ``scheduler``, or of a new LocalCluster of
    ``workers`` processes (default one per core), each pinned to its core, whose processes
    import nothing from the working folder (:func:`ptauv.isolation.children`, in force until
    ``close()``, which closes the client and the cluster)."""
    import contextlib

    from dask.distributed import Client, LocalCluster

    from ..isolation import children

    if scheduler:
        try:
            reach_scheduler(scheduler, SCHEDULER_TIMEOUT_S)
        except ValueError as exc:
            raise SweepError(f"--scheduler {exc}") from None
        try:
            client = Client(scheduler, timeout=SCHEDULER_TIMEOUT_S)
        except (OSError, TimeoutError, ValueError) as exc:
            raise SweepError(f"--scheduler {scheduler}: no Dask scheduler answered within "
                             f"{SCHEDULER_TIMEOUT_S:g} s ({type(exc).__name__}: {exc}); check "
                             "the address (tcp://HOST:PORT) and that the scheduler runs") from None
        return client, client.close
    n = workers or os.cpu_count() or 1
    stack = contextlib.ExitStack()
    stack.enter_context(children())  # the nannies restart workers later: for the whole life
    try:
        cluster = stack.enter_context(contextlib.closing(LocalCluster(
            n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
            silence_logs=40)))
        client = stack.enter_context(contextlib.closing(Client(cluster)))
    except BaseException:
        stack.close()
        raise
    if n <= (os.cpu_count() or 1):
        from distributed.diagnostics.plugin import WorkerPlugin

        class PinWorker(WorkerPlugin):
            name = "ptauv-pin"

            def setup(self, worker: Any) -> None:
                _pin_worker(worker)

        client.register_plugin(PinWorker())
    return client, stack.close


class WorkerWatch:
    """The Dask workers of a sweep: says once when one of them left while chunks were computed
    (it died or was stopped; the scheduler computes its chunks again on the others)."""

    def __init__(self, client: Any, log: Callable[[str], None]) -> None:
        self.client, self.log = client, log
        self.known = self._now()
        self.gone: set[str] = set()

    def _now(self) -> set[str]:
        try:
            return set(self.client.scheduler_info()["workers"])
        except Exception:  # noqa: BLE001  (a scheduler that does not answer: nothing to say)
            return set()

    def check(self) -> None:
        now = self._now()
        for w in sorted(self.known - now - self.gone):
            self.gone.add(w)
            self.log(f"worker {w} left while the sweep ran (it died or was stopped): the "
                     "chunks it held are computed again on the other workers")
        self.known |= now


def check_workers(client: Any) -> None:
    """Refuse (:class:`SweepError`) when a worker the client has now would compute in another
    environment than this process (:func:`ptauv.jax_config.check_environment`): asked of every
    worker before anything is written; workers that join later are checked with each chunk."""
    mine = environment()
    try:
        found = client.run(_worker_environment)
    except (OSError, TimeoutError) as exc:
        raise SweepError(f"the Dask workers could not be asked for their environment "
                         f"({type(exc).__name__}: {exc})") from None
    for address, env in sorted(found.items()):
        try:
            check_environment(mine, env, f"worker {address}")
        except EnvironmentMismatch as exc:
            raise SweepError(str(exc)) from None


def _worker_environment() -> dict[str, Any]:
    """In a Dask worker: what changes its results (:func:`ptauv.jax_config.environment`)."""
    return environment()
