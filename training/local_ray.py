"""A local Ray instance that listens on loopback only and authenticates, and a probe that
tells a Ray head from any other TCP service within seconds.

Ray starts its servers (GCS, raylet, workers, the driver, the runtime-env agent) on the
node's IP address: ``ray.init`` replaces a ``_node_ip_address`` of 127.0.0.1 by the
machine's external address (``ray._private.services.resolve_ip_for_localhost``), so a
local instance listened on every interface (``*:port``) and one agent on the external
address. :func:`init_local` starts it with the node address 127.0.0.1 kept as given (the
resolver is bypassed for the duration of ``ray.init``; every server then binds
127.0.0.1, which ``tests/test_hardening.py`` checks with ``ss -ltnp``), and with Ray's
token authentication (``RAY_AUTH_MODE=token``, Ray >= 2.52) using a fresh random token
per session held in the environment (``RAY_AUTH_TOKEN``; nothing is written to
``~/.ray``): another local user who finds a port cannot submit work.

:func:`probe_ray_head` sends the HTTP/2 client preface to ``HOST:PORT`` and requires a
SETTINGS frame back within the timeout: a Ray head's GCS is a gRPC (HTTP/2) server and
answers at once; a port that accepts TCP but is not Ray (a web server, sshd, a silent
listener) fails in seconds instead of Ray's minute of retries.
"""

from __future__ import annotations

import contextlib
import os
import secrets
import socket

LOOPBACK = "127.0.0.1"
_H2_PREFACE = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n" + b"\x00\x00\x00\x04\x00\x00\x00\x00\x00"


def auth_environment() -> dict:
    """The environment of a local session: token authentication with a fresh token."""
    return {"RAY_AUTH_MODE": "token", "RAY_AUTH_TOKEN": secrets.token_urlsafe(32)}


@contextlib.contextmanager
def _loopback_node_address(ray):
    from ray._private import services
    original = services.resolve_ip_for_localhost
    services.resolve_ip_for_localhost = lambda host: LOOPBACK if services.is_localhost(host) else original(host)
    try:
        yield
    finally:
        services.resolve_ip_for_localhost = original


def refresh_auth_config() -> None:
    """Make this process read ``RAY_AUTH_MODE``/``RAY_AUTH_TOKEN`` again: Ray caches both
    when it is imported (as ``ray.init`` does when it turns token mode on itself)."""
    from ray._raylet import AuthenticationTokenLoader, Config
    Config.initialize("")
    AuthenticationTokenLoader.instance().reset_cache()


def init_local(ray, **kwargs):
    """``ray.init(**kwargs)`` of a new local instance on 127.0.0.1 with token
    authentication (the caller restores ``RAY_AUTH_MODE``/``RAY_AUTH_TOKEN`` afterwards,
    then calls :func:`refresh_auth_config`)."""
    os.environ.update(auth_environment())
    refresh_auth_config()
    with _loopback_node_address(ray):
        return ray.init(_node_ip_address=LOOPBACK, **kwargs)


def probe_ray_head(host: str, port: int, timeout_s: float = 3.0) -> None:
    """ConnectionError unless ``host:port`` answers the HTTP/2 preface with a SETTINGS frame
    within ``timeout_s`` seconds (what a Ray head's gRPC GCS does)."""
    try:
        with socket.create_connection((host, port), timeout=timeout_s) as s:
            s.settimeout(timeout_s)
            s.sendall(_H2_PREFACE)
            head = b""
            while len(head) < 9:
                chunk = s.recv(9 - len(head))
                if not chunk:
                    break
                head += chunk
    except socket.timeout:
        raise ConnectionError(f"no answer within {timeout_s:g} s: not a Ray head (a gRPC server)") from None
    except OSError as e:
        raise ConnectionError(f"cannot reach it ({e.strerror or type(e).__name__})") from None
    if len(head) < 9 or head[3] != 0x04:
        raise ConnectionError("it answers, but not as a Ray head (a gRPC server) does")
