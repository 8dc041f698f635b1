"""The Dask client every distributed run shares: a local cluster or a scheduler (address or
scheduler file), TLS certificates for ``tls://`` schedulers, the plain-TCP warning and the
workers' version check."""

from __future__ import annotations

import json
import os
from pathlib import Path

from . import interrupts

_SECURITY = None      # the distributed.Security of tls:// schedulers (set_security)


def set_security(ca_file=None, cert=None, key=None):
    """TLS certificates for ``tls://`` schedulers (``--tls-ca-file``, ``--tls-cert``,
    ``--tls-key``): file paths, checked here (one line naming a missing one). Without them,
    Dask's own configuration (``distributed.comm.tls.ca-file``, ``.client.cert``,
    ``.client.key``) is used. Returns the ``distributed.Security`` in force (None: none set)."""
    global _SECURITY
    given = {"--tls-ca-file": ca_file, "--tls-cert": cert, "--tls-key": key}
    if not any(given.values()):
        _SECURITY = None
        return None
    for flag, path in given.items():
        if path and not Path(path).is_file():
            raise ValueError(f"{flag} {path} not found (looked at {Path(path).absolute()})")
    missing = [f for f in ("--tls-ca-file", "--tls-cert") if not given[f]]
    if not key and cert and not _pem_has_key(cert):
        missing.append("--tls-key")
    if missing:
        raise ValueError(f"TLS needs {', '.join(missing)} beside "
                         f"{', '.join(f for f, v in given.items() if v)} (the scheduler's CA "
                         f"certificate, this client's certificate and its key)")
    from distributed import Security

    _SECURITY = Security(tls_ca_file=str(ca_file), tls_client_cert=str(cert),
                         tls_client_key=str(key) if key else None, require_encryption=True)
    return _SECURITY


def _pem_has_key(path) -> bool:
    try:
        return "PRIVATE KEY" in Path(path).read_text(errors="ignore")
    except OSError:
        return False


def _security():
    """The Security for a tls:// scheduler: ``set_security``'s, else Dask's configured
    certificates, else None."""
    if _SECURITY is not None:
        return _SECURITY
    import dask

    if dask.config.get("distributed.comm.tls.ca-file", None):
        from distributed import Security

        return Security()
    return None


def _scheduler_address(scheduler: str) -> str:
    if scheduler.startswith("file:"):
        try:
            return str(json.loads(Path(scheduler[5:]).read_text()).get("address", ""))
        except (OSError, ValueError, AttributeError):
            raise ValueError(f"--scheduler-file {scheduler[5:]} is not a Dask scheduler file "
                             f"(JSON with an address)") from None
    return scheduler


def _warn_if_open(address: str) -> None:
    """A plain-TCP scheduler off this machine executes whatever any client that reaches it
    submits: say so (once per address)."""
    if address.startswith("tls://") or address in _WARNED:
        return
    if _is_loopback(address):
        return
    _WARNED.add(address)
    from ..runs.progress import log

    scheme = address.split("://", 1)[0] if "://" in address else "tcp"
    what = {"ws": "plain WebSocket", "wss": "WebSocket over TLS without this client's "
            "certificates", "inproc": "in-process"}.get(scheme, "plain TCP")
    log.warning("the scheduler %s is %s: anyone who can reach it can run code on its "
                "workers; use it only on a network you trust (tls:// with --tls-* "
                "certificates otherwise)", address, what)


def _is_loopback(address: str) -> bool:
    """Whether a scheduler address names this machine: ``localhost``, or an IP address of
    the loopback network (``127.0.0.0/8``, ``::1``), parsed as an address (so
    ``127.evil.example`` is not one)."""
    import ipaddress

    rest = address.split("://", 1)[-1]
    host = rest[1:].split("]", 1)[0] if rest.startswith("[") else rest.rsplit(":", 1)[0]
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


_WARNED: set = set()


def check_scheduler(scheduler: str) -> str:
    """``local``, ``inprocess``, ``file:PATH`` (a Dask scheduler file, the SLURM/dask-mpi
    convention) or a scheduler address (``tcp://host:port``, ``tls://host:port``,
    ``host:port``); else ValueError. A ``tls://`` scheduler needs certificates
    (``set_security`` or Dask's configuration)."""
    if not isinstance(scheduler, str) or not scheduler:
        raise ValueError(f"--scheduler must be local, inprocess, an address or file:PATH, got "
                         f"{scheduler}")
    if scheduler in ("local", "inprocess"):
        return scheduler
    if scheduler.startswith("file:"):
        path = Path(scheduler[5:])
        if not path.is_file():
            raise ValueError(f"--scheduler-file {path} not found (looked at {path.absolute()})")
        address = _scheduler_address(scheduler)
    elif "://" in scheduler or scheduler.rsplit(":", 1)[-1].isdigit():
        address = scheduler
    else:
        raise ValueError(f"--scheduler must be local, inprocess, a scheduler address "
                         f"(tcp://host:port or tls://host:port) or --scheduler-file PATH, got "
                         f"{scheduler}")
    if address.startswith("tls://") and _security() is None:
        raise ValueError(f"the scheduler {address} speaks TLS: give its certificates with "
                         f"--tls-ca-file, --tls-cert and --tls-key (or Dask's configuration "
                         f"distributed.comm.tls.*)")
    return scheduler


def _package_version() -> str:
    from .._util.version import __version__

    return __version__


def check_worker_versions(client) -> None:
    """Every worker must run the client's casadi-wake version (a table mixing versions would
    not be keyed by what determined it)."""
    mine = _package_version()
    theirs = client.run(_package_version)
    bad = {w: v for w, v in theirs.items() if v != mine}
    if bad:
        raise ValueError(f"workers run another casadi-wake than this client ({mine}): "
                         + ", ".join(f"{w} has {v}" for w, v in sorted(bad.items())))


def client(scheduler: str, n_workers: int | None):
    """``(cluster or None, Client)`` for ``scheduler``: a local cluster of ``n_workers``
    single-threaded processes (``local``), a scheduler address or ``file:PATH``; a remote
    scheduler's workers must run this casadi-wake version."""
    from dask.distributed import Client, LocalCluster

    if scheduler == "local":
        # workers inherit 'ignore SIGINT' and, through the environment, a logging level that
        # keeps their messages about an interrupt's shutdown quiet (cancelled tasks, and the
        # occasional ERROR of a heartbeat racing the closing scheduler); a task's own failure
        # still reaches the client as its exception
        old = os.environ.get("DASK_LOGGING__DISTRIBUTED")
        os.environ["DASK_LOGGING__DISTRIBUTED"] = "critical"
        try:
            with interrupts.signals_ignored():
                cluster = LocalCluster(n_workers=n_workers or os.cpu_count() or 1,
                                       threads_per_worker=1, processes=True,
                                       # the scheduler's HTTP server always starts; on an
                                       # OS-chosen loopback port it never collides with
                                       # another cluster's 8787 (nor warns about it) and is
                                       # not reachable from other hosts
                                       dashboard_address="127.0.0.1:0")
        finally:
            if old is None:
                os.environ.pop("DASK_LOGGING__DISTRIBUTED", None)
            else:
                os.environ["DASK_LOGGING__DISTRIBUTED"] = old
        return cluster, Client(cluster)
    address = _scheduler_address(scheduler)
    security = _security() if address.startswith("tls://") else None
    _warn_if_open(address)
    try:
        client = (Client(scheduler_file=scheduler[5:], security=security, timeout=20)
                  if scheduler.startswith("file:")
                  else Client(scheduler, security=security, timeout=20))
    except (OSError, TimeoutError) as exc:
        why = " ".join(str(exc).split())[:200] or type(exc).__name__
        raise ValueError(f"cannot connect to the Dask scheduler at {address}"
                         + (" (is its certificate the one given with --tls-ca-file?)"
                            if address.startswith("tls://") else "") + f": {why}") from None
    try:
        check_worker_versions(client)
    except Exception:
        client.close()
        raise
    return None, client
