"""Which dask scheduler a run connects to, and how (``docs/safety.md``).

A dask cluster can run code in the client that connects to it: the client unpickles the results its workers
send. So a run connects only to a scheduler the user chose. A campaign file, the kind of file people send each
other, may name only ``"local"`` (a cluster this process starts on 127.0.0.1) or a scheduler on a loopback
address (:func:`campaign_scheduler_allowed`); any other address comes from the command line
(``--scheduler``) or from the user's own dask configuration (``scheduler-address``, e.g. the environment
variable ``DASK_SCHEDULER_ADDRESS`` or ``~/.config/dask/*.yaml``), in that order of precedence
(:func:`resolve_scheduler`).

TLS: ``--tls-ca-file``, ``--tls-cert`` and ``--tls-key`` (or dask's own configuration,
``distributed.comm.tls.*``) build a :class:`distributed.security.Security` (:func:`make_security`) for a
``tls://`` scheduler.

:func:`probe_scheduler` asks a scheduler who it is with dask's own comm layer and nothing unpickled
(``deserialize=False``): an address where something else answers (an HTTP server, a program that sends
garbage) is one line, not a traceback.
"""

from __future__ import annotations

import asyncio
import ipaddress
import os
import time
from urllib.parse import urlsplit

from ..common.errors import CampaignError

__all__ = [
    "SCHEMES",
    "campaign_scheduler_allowed",
    "make_security",
    "parse_address",
    "probe_scheduler",
    "resolve_scheduler",
]

SCHEMES = ("tcp", "tls")
CONFIG_KEY = "scheduler-address"  # dask's own configuration key (environment: DASK_SCHEDULER_ADDRESS)
PASS_REMOTE = (
    "a campaign file may name only 'local' or a scheduler on a loopback address (127.0.0.1, ::1, localhost): a dask "
    "cluster can run code in the client, so the machine a run connects to is the user's choice, not the file's; "
    "pass it on the command line: --scheduler {address} (or set DASK_SCHEDULER_ADDRESS)"
)


def parse_address(address: str) -> tuple[str, str, int] | None:
    """``(scheme, host, port)`` of ``SCHEME://HOST:PORT`` (``HOST:PORT`` is tcp), or None if it is not one."""
    try:
        parts = urlsplit(address if "://" in address else f"tcp://{address}")
        host, port = parts.hostname, parts.port
    except ValueError:
        return None
    if parts.scheme not in SCHEMES or not host or port is None or parts.path not in ("", "/"):
        return None
    return parts.scheme, host, port


def _is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def campaign_scheduler_allowed(address: str) -> str | None:
    """None if a campaign file may name ``address`` (``"local"`` or a loopback ``tcp://``/``tls://`` address),
    else the reason, with how to pass it instead."""
    if address == "local":
        return None
    parsed = parse_address(address)
    if parsed is None:
        return f"expected 'local' or tcp://HOST:PORT (or tls://HOST:PORT) on a loopback address, got {address!r}"
    if not _is_loopback(parsed[1]):
        return PASS_REMOTE.format(address=address)
    return None


def resolve_scheduler(command_line: str | None, campaign: str) -> tuple[str, str]:
    """The scheduler address a run uses and where it came from: ``--scheduler``, else dask's configuration
    (``scheduler-address``), else the campaign's ``[execution] scheduler`` (already checked by
    :func:`campaign_scheduler_allowed`)."""
    if command_line:
        return command_line, "--scheduler"
    import dask.config

    configured = dask.config.get(CONFIG_KEY, None)
    if configured:
        return str(configured), f"dask configuration {CONFIG_KEY!r} (DASK_SCHEDULER_ADDRESS)"
    return campaign, "[execution.scheduler]"


def make_security(ca_file: str | None = None, cert: str | None = None, key: str | None = None):
    """A :class:`distributed.security.Security` for the client: the given files (``ca_file`` and ``cert``
    together; ``key`` if not in ``cert``), encryption then required; none given: dask's configuration
    (``distributed.comm.tls.*``).

    Raises
    ------
    CampaignError
        A file missing or unreadable, or only part of the set given.
    """
    from distributed.security import Security

    given = {"--tls-ca-file": ca_file, "--tls-cert": cert, "--tls-key": key}
    if not any(given.values()):
        return Security()
    if not (ca_file and cert):
        missing = [k for k in ("--tls-ca-file", "--tls-cert") if not given[k]]
        raise CampaignError(f"{', '.join(missing)}: missing; TLS needs the CA file and the client certificate")
    for option, path in given.items():
        if path and not os.access(path, os.R_OK):
            raise CampaignError(f"{option} = {path!r}: cannot be read")
    try:
        return Security(tls_ca_file=ca_file, tls_client_cert=cert, tls_client_key=key or None, require_encryption=True)
    except (OSError, ValueError) as error:
        raise CampaignError(f"--tls-*: unusable TLS settings: {type(error).__name__}: {error}") from None


async def _identity(address: str, security, timeout: float) -> dict:
    from distributed.comm import connect

    args = security.get_connection_args("client")
    comm = await connect(address, timeout=timeout, deserialize=False, **args)
    try:
        await asyncio.wait_for(comm.write({"op": "identity", "reply": True}), timeout)
        return await asyncio.wait_for(comm.read(), timeout)
    finally:
        comm.abort()


def probe_scheduler(address: str, where: str, security, *, timeout: float = 5.0, worker_wait: float = 10.0) -> None:
    """Check that a dask scheduler with at least one worker answers at ``address``: dask's handshake and an
    ``identity`` request (each bounded by ``timeout`` s, nothing unpickled), repeated until it reports a worker
    (``worker_wait`` s).

    Raises
    ------
    CampaignError
        Naming ``where`` and what was found.
    """
    deadline = time.monotonic() + worker_wait
    while True:
        try:
            reply = asyncio.run(_identity(address, security, timeout))
        except Exception as error:  # whatever the other end sent: one line naming it, never a traceback
            text = " ".join(f"{type(error).__name__}: {error}".split())[:300]
            raise CampaignError(
                f"{where} = {address!r}: no dask scheduler answers there ({text}); check the address, its "
                "TLS settings (--tls-ca-file, --tls-cert, --tls-key) and that the scheduler runs"
            ) from None
        if not isinstance(reply, dict) or reply.get("type") != "Scheduler":
            raise CampaignError(
                f"{where} = {address!r}: something answers there, but not a dask scheduler "
                f"(it said {str(reply)[:80]!r})"
            )
        if reply.get("n_workers", len(reply.get("workers") or {})):
            return
        if time.monotonic() > deadline:
            raise CampaignError(
                f"{where} = {address!r}: the dask scheduler has no workers (waited {worker_wait:g} s); "
                f"start some with: dask worker {address} --nthreads 1"
            )
        time.sleep(0.25)
