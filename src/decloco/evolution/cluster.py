"""Ray for EvoTorch's actors: join an existing cluster, or start a private local one.

Two EvoTorch 0.6.1 / Ray pitfalls are avoided here rather than left to ``ray.init()``'s
defaults (docs/training.md, "Using more machines: Ray"): a plain ``ray.init()`` reads ``ray_current_cluster`` in Ray's temp folder
and, if a dead cluster left it behind, waits for that cluster forever; so a local cluster is
started with ``address="local"`` in a fresh temp folder of its own (removed afterwards). And
no actor ever asks for a GPU (see ``LocomotionProblem``).
"""

from __future__ import annotations

import contextlib
import logging
import os
import shutil
import socket
import tempfile
from collections.abc import Iterator

from decloco.errors import UserError

PROBE_SECONDS = 10.0
SETUP_HOOK = "decloco.evolution.evotorch_import.import_evotorch"  # run first in every Ray worker of a run


def cluster_address(flag: str | None) -> str | None:
    """The cluster to join: ``--ray-address``, else ``RAY_ADDRESS``, else None (start a local one)."""
    if flag:
        return flag
    return os.environ.get("RAY_ADDRESS") or None


@contextlib.contextmanager
def ray_session(address: str | None) -> Iterator[str]:
    """Ray initialised for this process: joined at ``address``, or a new local cluster.

    Yields a one-line description of the cluster. Leaves the cluster as it found it: a joined
    cluster keeps running, a local one is shut down and its temp folder removed.
    """
    import ray

    if ray.is_initialized():  # someone (a test, a notebook) set Ray up already: use it as is
        yield "the Ray session already open in this process"
        return
    temp_dir = None
    # Each actor's worker imports EvoTorch first through decloco's import, without the loggers'
    # libraries and pycma (evotorch_import.py): 9.6 s instead of 22 s for a smoke run's first
    # generation with 2 actors here, where every actor's start is in it.
    options = dict(include_dashboard=False, log_to_driver=False, configure_logging=True,
                   logging_level=logging.WARNING, runtime_env={"worker_process_setup_hook": SETUP_HOOK})
    try:
        if address is None:
            # Short path: Ray's socket names under it must stay below the 107-byte Unix limit.
            temp_dir = tempfile.mkdtemp(prefix="decloco-ray-", dir="/tmp" if os.path.isdir("/tmp") else None)
            ray.init(address="local", _temp_dir=temp_dir, **options)
        else:
            _check_reachable(address)
            ray.init(address=address, **options)
    except (ConnectionError, RuntimeError, ValueError) as error:
        if temp_dir is not None:
            shutil.rmtree(temp_dir, ignore_errors=True)
        where = f"the Ray cluster at {address}" if address else "a local Ray cluster"
        message = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        raise UserError(f"cannot start or join {where}: {message}") from None
    try:
        cpus = int(ray.cluster_resources().get("CPU", 0))
        yield (f"Ray cluster at {address} ({cpus} CPUs)" if address else f"local Ray cluster ({cpus} CPUs)")
    finally:
        ray.shutdown()
        if temp_dir is not None:
            shutil.rmtree(temp_dir, ignore_errors=True)


def _check_reachable(address: str) -> None:
    """UserError unless something listens at a host:port address: Ray itself, given an address
    where nothing answers, retries for many minutes before it gives up."""
    target = address.split("://", 1)[-1]
    host, _, port = target.rpartition(":")
    if not host or not port.isdigit():
        return  # "auto" and the like: left to Ray
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=PROBE_SECONDS).close()
    except OSError as error:
        reason = error.strerror or type(error).__name__
        raise UserError(f"cannot reach the Ray cluster at {address} ({reason}): is its head running "
                        "('ray start --head') and the address right?") from None
