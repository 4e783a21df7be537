"""Ray, for the work that outgrows one machine: ``eval.py --ray`` and ``sweep.py`` (the ``[cluster]`` extra).

Ray is optional: nothing here imports it until a command asks for it, and then :func:`require_ray` says, in one
line, how to install it. ``address`` is Ray's own: ``None`` starts a local Ray inside this process (the default,
no set-up), ``"auto"`` joins the cluster this machine belongs to (``ray start --head`` / ``ray start
--address=HEAD:6379``), ``"host:port"`` a cluster's head (its GCS port) and ``"ray://host:port"`` Ray Client's
server on a head. A named head that does not answer, or answers but does not speak gRPC (the protocol of Ray's
GCS and of its client server), is refused before Ray is started (:func:`check_address`): Ray itself would wait
for it for a minute, or, at a port of something else, retry for longer.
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
    except NotARayHead as e:
        raise ClusterError(
            f"--address {address}: {target[0]}:{target[1]} answers, but not as a Ray head does ({e}); is it the "
            "head's GCS port (6379 by default) or, with ray://, its client port (10001)?"
        ) from None
    except OSError as e:
        what = what or f"nothing answers at {target[0]}:{target[1]}"
        raise ClusterError(
            f"--address {address}: {what} ({e.strerror or type(e).__name__}); is the head started (`ray start "
            "--head`; `ray stop` clears an old one) and the port open?"
        ) from None


#: HTTP/2's client connection preface and an empty SETTINGS frame (RFC 9113, section 3.4): what a gRPC client
#: sends first; a gRPC server's first frame in reply is a SETTINGS frame (type 0x4)
HTTP2_PREFACE = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n" + bytes([0, 0, 0, 4, 0, 0, 0, 0, 0])
HTTP2_SETTINGS = 4


class NotARayHead(OSError):
    """Something listens at the address, but it does not answer as gRPC (Ray's protocol) does."""


def probe(host: str, port: int, timeout_s: float) -> None:
    """A TCP connection to ``host:port`` within ``timeout_s`` [s] whose server answers HTTP/2's preface with a
    SETTINGS frame, as Ray's GCS and Ray Client's server (both gRPC) do; closed at once. OSError if there is no
    connection, NotARayHead (an OSError) if there is no such answer within the time. With RAY_USE_TLS set, the TCP
    connection alone: the first bytes are then TLS's handshake."""
    with socket.create_connection((host, port), timeout=timeout_s) as s:
        if os.environ.get("RAY_USE_TLS", "0").lower() in ("1", "true"):
            return
        s.settimeout(timeout_s)
        try:
            s.sendall(HTTP2_PREFACE)
            head = b""
            while len(head) < 9:  # a frame header: 3 bytes of length, 1 of type, 1 of flags, 4 of stream id
                chunk = s.recv(9 - len(head))
                if not chunk:
                    break
                head += chunk
        except TimeoutError:
            raise NotARayHead(f"no HTTP/2 answer within {timeout_s:g} s") from None
        except OSError as e:  # reset by a server that took the preface for garbage
            raise NotARayHead(f"the connection was closed: {e.strerror or type(e).__name__}") from None
        if len(head) < 9 or head[3] != HTTP2_SETTINGS:
            raise NotARayHead(f"its first bytes {head!r} are not HTTP/2's SETTINGS frame")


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
