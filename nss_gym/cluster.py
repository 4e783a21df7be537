"""Ray, for the work that outgrows one machine: ``eval.py --ray`` and ``sweep.py`` (the ``[cluster]`` extra).

Ray is optional: nothing here imports it until a command asks for it, and then :func:`require_ray` says, in one
line, how to install it. ``address`` is Ray's own: ``None`` starts a local Ray inside this process (the default,
no set-up), ``"auto"`` joins the cluster this machine belongs to (``ray start --head`` / ``ray start
--address=HEAD:6379``), ``"host:port"`` a cluster's head (its GCS port) and ``"ray://host:port"`` Ray Client's
server on a head. A named head that does not answer is refused before Ray is started (:func:`check_address`):
Ray itself would wait for it for a minute.
"""

from __future__ import annotations

import os
import socket
import tempfile
from collections.abc import Callable
from pathlib import Path

#: how to get Ray, for the one-line error of a command that needs it
INSTALL_HINT = 'pip install -e ".[cluster]"'
#: how long a named head may take to accept a TCP connection before it is called unreachable [s]
CONNECT_TIMEOUT_S = 3.0


class ClusterError(ValueError):
    """A cluster that cannot be used (Ray missing, a head that does not answer): one line, before any work."""


def require_ray(command: str):
    """The ``ray`` module, or ClusterError naming ``command`` and the install that brings it."""
    try:
        import ray
        import ray.tune  # the [cluster] extra is Ray with Tune
    except ImportError:
        raise ClusterError(f"{command} needs Ray (with Tune), which is not installed: {INSTALL_HINT}") from None
    return ray


def parse_address(address: str | None) -> tuple[str, int] | None:
    """The (host, port) a named head listens on, None for the local Ray (``None``) or ``auto``; ClusterError
    if ``address`` is not ``auto``, ``host:port`` or ``ray://host:port``."""
    if address is None or address == "auto":
        return None
    rest = address.removeprefix("ray://")
    host, sep, port = rest.rpartition(":")
    if not sep or not host or not port.isdigit() or not 1 <= int(port) <= 65535:
        raise ClusterError(
            f"--address {address!r} is not a Ray address: give auto, HOST:PORT (a head's GCS, 6379 by default) or "
            "ray://HOST:PORT (Ray Client, 10001 by default)"
        )
    return host.strip("[]"), int(port)


def current_cluster_file() -> Path:
    """Where ``ray start`` writes the address of the cluster this machine joined, which ``auto`` reads."""
    return Path(os.environ.get("RAY_TMPDIR", tempfile.gettempdir())) / "ray" / "ray_current_cluster"


def check_address(address: str | None, timeout_s: float = CONNECT_TIMEOUT_S) -> None:
    """Before Ray is started: a named head accepts a TCP connection within ``timeout_s`` [s] (ClusterError in one
    line if not); so does the head ``auto`` would join (the last ``ray start`` here: a cluster stopped without
    ``ray stop`` leaves its address behind, and Ray would wait for it). With no cluster to join at all Ray
    itself says so at once."""
    target, what = parse_address(address), None
    if address == "auto" and not os.environ.get("RAY_ADDRESS") and current_cluster_file().is_file():
        last = current_cluster_file().read_text().strip()
        try:
            target = parse_address(last)
        except ClusterError:
            return  # not an address: Ray's to read
        what = f"the cluster this machine last joined ({last}, in {current_cluster_file()}) does not answer"
    if target is None:
        return
    try:
        probe(*target, timeout_s)
    except OSError as e:
        what = what or f"nothing answers at {target[0]}:{target[1]}"
        raise ClusterError(
            f"--address {address}: {what} ({e.strerror or type(e).__name__}); is the head started (`ray start "
            "--head`; `ray stop` clears an old one) and the port open?"
        ) from None


def probe(host: str, port: int, timeout_s: float) -> None:
    """A TCP connection to ``host:port`` within ``timeout_s`` [s], closed at once; OSError if none."""
    with socket.create_connection((host, port), timeout=timeout_s):
        pass


def init(address: str | None, command: str, **kwargs):
    """Connect to (or start) Ray for ``command``: the module, initialised. Checks come first (Ray installed, the
    address reachable); an address Ray then refuses is a ClusterError too."""
    ray = require_ray(command)
    check_address(address)
    if ray.is_initialized():
        return ray
    try:
        # "local": a new Ray in this process, never a cluster an old `ray start` left its address for
        ray.init(address=address or "local", logging_level="ERROR", log_to_driver=False, **kwargs)
    except (ConnectionError, RuntimeError, ValueError) as e:
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise ClusterError(f"--address {address}: Ray could not connect ({first})") from None
    return ray


def call(fn: Callable, args: tuple, kwargs: dict):
    """``fn(*args, **kwargs)``: a task that runs any function of the package (:func:`run_tasks`)."""
    return fn(*args, **kwargs)


def run_tasks(calls: list[tuple], ray, on_done: Callable[[], None] | None = None) -> list:
    """``[fn(*args, **kwargs) for fn, args, kwargs in calls]``, each call a Ray task (one CPU each), the results in
    the order of ``calls`` whatever order they finish in; ``on_done()`` as each one finishes (a progress bar). The
    calls are shipped by value (pickled by Ray between this process and its workers, never read from a file)."""
    remote = ray.remote(num_cpus=1)(call)
    refs = [remote.remote(*c) for c in calls]
    index = {ref: i for i, ref in enumerate(refs)}
    results: list = [None] * len(refs)
    pending = list(refs)
    while pending:
        done, pending = ray.wait(pending, num_returns=1)
        for ref in done:
            results[index[ref]] = ray.get(ref)
            if on_done is not None:
                on_done()
    return results


__all__ = ["INSTALL_HINT", "ClusterError", "call", "check_address", "init", "parse_address", "require_ray", "run_tasks"]
