"""Where the work of ``python -m bench`` and ``python -m datagen`` runs: ``executor: local | ray``.

``local`` is each stage's own process pool (``bench/runner.py``, ``datagen/generate.py``); this
module holds what both share for ``ray``: one Ray session (:func:`ray_session`) and two ways to
run work on it, each yielding results as they finish so that the caller writes them at once (its
resume unit stays what it was):

* :meth:`RaySession.map`: one Ray task per item for pure work (a datagen shard); Ray runs a task
  again when its worker process dies (``max_retries``).
* :meth:`RaySession.run_groups`: long-lived workers (Ray actors, one CPU each) that keep a costly
  state between items (the benchmark's :class:`bench.episodes.EpisodeFactory` and its crowd
  cache); the items of one group go to one worker in order (the planners of one benchmark run
  share its crowd). A worker that dies loses only the items it had not finished: they are
  submitted again, as one group, to a new worker; an item is returned once.

Ray is imported only when a Ray session starts: ``import executors`` is cheap and works without
Ray (the configs import :data:`EXECUTORS` to validate the field). Ray is the optional ``cluster``
extra (``pip install 'namr-rrt[cluster]'``); the plugin never imports this module or Ray.
"""

from __future__ import annotations

import importlib.util
import logging
import os
import socket
from collections import deque
from collections.abc import Callable, Generator, Iterable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any

__all__ = ["EXECUTORS", "ExecutorError", "RaySession", "RayWorker", "ray_available", "ray_session"]

#: Values of the ``executor`` config field of ``bench`` and ``datagen``.
EXECUTORS = ("local", "ray")
#: How to get Ray.
INSTALL_HINT = "pip install 'namr-rrt[cluster]' (or pip install ray)"

log = logging.getLogger(__name__)


class ExecutorError(RuntimeError):
    """Ray is not installed, the cluster cannot be reached or has no CPU (raised before any work)."""


def ray_available() -> bool:
    """True when the ``ray`` package can be imported (without importing it)."""
    return importlib.util.find_spec("ray") is not None


def _import_ray() -> Any:
    try:
        import ray
    except ImportError as exc:
        raise ExecutorError(f"executor=ray needs the ray package ({exc}); {INSTALL_HINT}") from None
    return ray


@contextmanager
def ray_session(address: str | None = None, num_cpus: int | None = None) -> Iterator[RaySession]:
    """A Ray session for the duration of the block.

    Which cluster: the session this process already started (``ray.init`` before the call, as
    the tests and notebooks do; it is left running); else the cluster at ``address`` (``host:port``
    of a ``ray start --head``, or ``ray://host:10001``, or ``auto``); else the one named by the
    ``RAY_ADDRESS`` environment variable (Ray's own rule); else a new local cluster of
    ``num_cpus`` CPUs (None: every core), shut down at the end of the block.

    Raises:
        ExecutorError: Ray is not installed, or the cluster cannot be reached or has no CPU.
    """
    ray = _import_ray()
    if ray.is_initialized():
        yield RaySession(ray, "the running Ray session")
        return
    quiet = {"logging_level": logging.WARNING, "configure_logging": True}
    env = os.environ.get("RAY_ADDRESS")
    _check_reachable(address or env)
    try:
        if address:
            ray.init(address=address, **quiet)
            where = f"Ray cluster {address}"
        elif env:
            ray.init(**quiet)
            where = f"Ray cluster {env} (RAY_ADDRESS)"
        else:
            ray.init(address="local", num_cpus=num_cpus, include_dashboard=False, **quiet)
            where = "local Ray cluster"
    except (ConnectionError, ValueError, RuntimeError) as exc:
        target = address or env or "a new local cluster"
        raise ExecutorError(f"cannot start Ray on {target}: {exc}") from None
    try:
        session = RaySession(ray, where)
        if session.cpus() < 1:
            raise ExecutorError(f"the {where} has no CPU to run on ({ray.cluster_resources()})")
        yield session
    finally:
        ray.shutdown()


def _check_reachable(address: str | None, timeout_s: float = 10.0) -> None:
    """Fail at once when a ``host:port`` (or ``ray://host:port``) address does not answer: Ray
    itself waits minutes for an unreachable cluster. Other forms (``auto``, ``local``) pass."""
    if not address or address in ("auto", "local"):
        return
    host, _, port = address.removeprefix("ray://").rpartition(":")
    if not host or not port.isdigit():
        return
    try:
        socket.create_connection((host, int(port)), timeout=timeout_s).close()
    except OSError as exc:
        raise ExecutorError(
            f"no Ray cluster answers at {address} ({exc}); start one with `ray start --head` or check the address"
        ) from None


class RayWorker:
    """The body of a Ray actor of :meth:`RaySession.run_groups`: ``make_worker()`` once, then
    ``call(item)`` = ``worker(item)`` per item (in its process title: ``ray::RayWorker.call``)."""

    def __init__(self, make_worker: Callable[[], Callable[[Any], Any]]) -> None:
        self._worker = make_worker()

    def call(self, item: Any) -> Any:
        """The worker's result for one item."""
        return self._worker(item)


class RaySession:
    """An initialised Ray (see :func:`ray_session`)."""

    def __init__(self, ray: Any, where: str) -> None:
        self.ray = ray
        self.where = where

    def cpus(self) -> int:
        """CPUs of the cluster now."""
        return int(self.ray.cluster_resources().get("CPU", 0))

    def worker_count(self, workers: int | None) -> int:
        """Workers to start: ``workers`` (0 or None: one per cluster CPU), at most the cluster's CPUs
        (a worker holds one CPU; more would wait for a free one forever)."""
        cpus = max(self.cpus(), 1)
        return min(workers or cpus, cpus)

    def describe(self) -> str:
        """``<where>, <n> CPUs`` for reports."""
        return f"{self.where}, {self.cpus()} CPUs"

    def _result(self, ref: Any) -> Any:
        """``ray.get(ref)``; an exception raised by the task's own code is raised again as itself
        (its remote traceback chained), so callers catch their usual error types."""
        try:
            return self.ray.get(ref)
        except self.ray.exceptions.RayTaskError as err:
            cause = err.cause if isinstance(err.cause, Exception) else None
            if cause is None:
                raise
            raise cause from err

    def map(
        self, func: Callable[..., Any], args: Sequence[tuple[Any, ...]], max_retries: int = 3
    ) -> Generator[tuple[int, Any], None, None]:
        """``(i, func(*args[i]))`` for every ``i``, in the order the tasks finish (close the
        generator, e.g. with ``contextlib.closing``, before the session ends).

        ``func`` must be a pure, module-level function: a task whose worker dies is run again (up
        to ``max_retries`` times); an exception raised by ``func`` is raised here (not retried), and
        the tasks still running are cancelled. One CPU per task.
        """
        ray = self.ray
        remote = ray.remote(num_cpus=1, max_retries=max_retries, retry_exceptions=False)(func)
        pending = {remote.remote(*a): i for i, a in enumerate(args)}
        try:
            while pending:
                ready, _ = ray.wait(list(pending), num_returns=1)
                for ref in ready:
                    yield pending.pop(ref), self._result(ref)
        finally:
            for ref in pending:
                ray.cancel(ref, force=True)

    def run_groups(
        self,
        make_worker: Callable[[], Callable[[Any], Any]],
        groups: Iterable[Sequence[Any]],
        workers: int,
        max_attempts: int = 3,
    ) -> Generator[tuple[Any, Any], None, None]:
        """``(item, worker(item))`` for every item of every group, in the order they finish (close
        the generator, e.g. with ``contextlib.closing``, before the session ends: that stops the
        workers).

        ``workers`` actors (one CPU each, at most one per group) each build ``worker =
        make_worker()`` (a picklable callable, e.g. a ``functools.partial`` of a module-level
        class) and take one group at a time, its items in order. When an actor dies (its process
        killed, its node lost), the items it had not returned go back to the front of the queue as
        one group for a new actor; an item is returned exactly once.

        Raises:
            RuntimeError: ``worker(item)`` raised (the remote traceback in the message), or an item
                lost its worker ``max_attempts`` times (it may be what kills them).
        """
        ray = self.ray
        actor_class = ray.remote(num_cpus=1, max_restarts=0, max_task_retries=0)(RayWorker)
        queue: deque[list[tuple[int, Any]]] = deque()
        count = 0
        for group in groups:
            entries = [(count + k, item) for k, item in enumerate(group)]
            count += len(entries)
            if entries:
                queue.append(entries)
        attempts = [0] * count
        assigned: dict[Any, list[tuple[int, Any, Any]]] = {}  # actor -> [(uid, item, ref)] in order
        owner: dict[Any, Any] = {}  # ref -> actor

        def give(actor: Any) -> None:
            entries = queue.popleft()
            calls = [(uid, item, actor.call.remote(item)) for uid, item in entries]
            assigned[actor] = calls
            for _, _, ref in calls:
                owner[ref] = actor

        def retire(actor: Any) -> None:
            assigned.pop(actor, None)
            ray.kill(actor)

        try:
            for _ in range(max(1, min(workers, len(queue)))):
                give(actor_class.remote(make_worker))
            while owner:
                ready, _ = ray.wait(list(owner), num_returns=1)
                ref = ready[0]
                actor = owner.pop(ref)
                calls = assigned[actor]
                try:
                    result = ray.get(ref)
                except ray.exceptions.RayActorError as err:
                    yield from self._requeue(actor, calls, owner, queue, attempts, max_attempts, err)
                    retire(actor)
                    if queue:
                        give(actor_class.remote(make_worker))
                    continue
                except ray.exceptions.RayTaskError as err:
                    raise RuntimeError(f"a Ray worker failed:\n{err}") from None
                done = next(c for c in calls if c[2] == ref)
                calls.remove(done)
                yield done[1], result
                if not calls:
                    if queue:
                        give(actor)
                    else:
                        retire(actor)
        finally:
            for actor in list(assigned):
                ray.kill(actor)

    def _requeue(
        self,
        actor: Any,
        calls: list[tuple[int, Any, Any]],
        owner: dict[Any, Any],
        queue: deque[list[tuple[int, Any]]],
        attempts: list[int],
        max_attempts: int,
        err: Exception,
    ) -> Iterator[tuple[Any, Any]]:
        """A dead actor's calls: those that finished before it died are returned, the others go back
        to the front of the queue as one group."""
        ray = self.ray
        lost: list[tuple[int, Any]] = []
        for uid, item, ref in calls:
            owner.pop(ref, None)
            try:
                result = ray.get(ref)
            except ray.exceptions.RayActorError:
                lost.append((uid, item))
                continue
            except ray.exceptions.RayTaskError as task_err:
                raise RuntimeError(f"a Ray worker failed:\n{task_err}") from None
            yield item, result
        for uid, item in lost:
            attempts[uid] += 1
            if attempts[uid] >= max_attempts:
                raise RuntimeError(f"{item!r} lost its Ray worker {attempts[uid]} times; the last time: {err}")
        if lost:
            log.warning(
                "a Ray worker died (%s); submitting its %d unfinished item(s) again",
                str(err).splitlines()[0],
                len(lost),
            )
            queue.appendleft(lost)
