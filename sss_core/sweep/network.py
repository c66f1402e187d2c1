"""Where a sweep listens and how it reaches a scheduler: loopback by default, the dashboard's address, TLS.

What listens
    A sweep on this machine starts a ``LocalCluster``: its scheduler, one
    nanny per worker (in the sweep's own process) and the worker processes
    each listen on a port of 127.0.0.1, and so does the scheduler's HTTP
    server (the dashboard, and Dask's JSON, Prometheus and health pages).
    Nothing listens beyond loopback unless ``--dashboard`` names another
    address; ``--dashboard off`` closes the HTTP server altogether
    (:data:`DASHBOARD_OFF`).
How a scheduler is reached
    ``tcp://HOST:PORT`` (or ``HOST:PORT``) is plain TCP: anyone on the path
    reads the cases and their results, so a host that is not this machine
    gets a note saying so. ``tls://HOST:PORT`` is TLS with Dask's own
    mutual authentication (:class:`distributed.security.Security`): the
    sweep presents a certificate (``--tls-cert``, ``--tls-key``) signed by
    the cluster's CA and checks the scheduler's against that CA
    (``--tls-ca-file``), the same names and files as ``dask scheduler`` and
    ``dask worker``. What is not given on the command line is read from
    Dask's configuration (``distributed.comm.tls.ca-file``,
    ``distributed.comm.tls.client.cert``, ``distributed.comm.tls.client.key``).

The functions here only read: addresses are classified without resolving a
name or opening a socket, and certificate files are loaded as the
connection will load them, so that a bad file is one sentence before
anything starts.
"""

from __future__ import annotations

import ipaddress
import os
import ssl
from dataclasses import dataclass
from typing import Any

from sss_core.errors import SSSInputError

#: The local cluster's dashboard by default: this machine only, on a free port (8787 may be another cluster's).
DEFAULT_DASHBOARD = "127.0.0.1:0"
#: ``--dashboard off``: no HTTP server at all.
DASHBOARD_OFF = "off"
#: The schemes ``sss sweep --scheduler`` takes, and whether each is encrypted.
SCHEMES = {"tcp": False, "tls": True}
#: Where each TLS file comes from when the command line does not name it: Dask's configuration keys.
TLS_CONFIG_KEYS = {"--tls-ca-file": "distributed.comm.tls.ca-file",
                   "--tls-cert": "distributed.comm.tls.client.cert",
                   "--tls-key": "distributed.comm.tls.client.key"}


def is_loopback(host: str) -> bool:
    """Whether ``host`` is this machine by its name alone: a loopback IP address, ``localhost`` or ``*.localhost``.

    No name is resolved (a name could resolve to anything, and resolving
    it is traffic); any other name counts as another machine.

    Examples
    --------
    >>> from sss_core.sweep.network import is_loopback
    >>> [is_loopback(h) for h in ("127.0.0.1", "127.8.9.10", "::1", "localhost", "node.localhost")]
    [True, True, True, True, True]
    >>> [is_loopback(h) for h in ("", "0.0.0.0", "::", "10.0.0.5", "192.0.2.1", "cluster.example.org")]
    [False, False, False, False, False, False]
    """
    name = host.strip().strip("[]").rstrip(".").lower()
    if name == "localhost" or name.endswith(".localhost"):
        return True
    try:
        address = ipaddress.ip_address(name)
    except ValueError:
        return False
    if isinstance(address, ipaddress.IPv6Address) and address.ipv4_mapped is not None:
        return address.ipv4_mapped.is_loopback
    return address.is_loopback


def _host_and_port(text: str, *, what: str, example: str) -> tuple[str, int]:
    """``HOST:PORT`` (``[IPv6]:PORT``, or ``:PORT`` for every interface) split; one sentence when it is not one."""
    host, colon, port_text = text.rpartition(":")
    if not colon or not port_text.isdigit() or not 0 <= int(port_text) <= 65535:
        raise SSSInputError(f"{what} '{text}' is not HOST:PORT with a port from 0 to 65535; give one such as "
                            f"{example}.")
    if host.startswith("[") != host.endswith("]") or (":" in host and not host.startswith("[")):
        raise SSSInputError(f"{what} '{text}' has an IPv6 host without brackets; write it as [HOST]:PORT.")
    return host.strip("[]"), int(port_text)


def dashboard_address(value: str | None) -> str | None:
    """The local cluster's dashboard address for Dask from ``--dashboard``; None for ``off``.

    ``HOST:PORT`` listens there (port 0: a free one); ``:PORT`` listens on
    every interface, as Dask reads it, and so does ``0.0.0.0:PORT``.

    Examples
    --------
    >>> from sss_core.sweep.network import dashboard_address
    >>> dashboard_address(None), dashboard_address("off"), dashboard_address("127.0.0.1:8787")
    ('127.0.0.1:0', None, '127.0.0.1:8787')
    >>> dashboard_address("localhost:99999")
    Traceback (most recent call last):
    ...
    sss_core.errors.SSSInputError: --dashboard 'localhost:99999' is not HOST:PORT with a port from 0 to 65535; give one such as 127.0.0.1:8787, or off.
    """
    if value is None:
        return DEFAULT_DASHBOARD
    if value.strip().lower() in (DASHBOARD_OFF, "none"):
        return None
    _host_and_port(value.strip(), what="--dashboard", example="127.0.0.1:8787, or off")
    return value.strip()


def dashboard_note(address: str | None) -> str | None:
    """A note when the dashboard listens beyond this machine (the person asked for it; say what it means).

    Examples
    --------
    >>> from sss_core.sweep.network import dashboard_note
    >>> dashboard_note("127.0.0.1:0") is None, dashboard_note(None) is None
    (True, True)
    >>> print(dashboard_note(":8787"))
    the dashboard listens on every network interface (:8787): anyone who can reach this machine sees the sweep's tasks and workers without a password; give --dashboard 127.0.0.1:PORT to keep it on this machine.
    """
    if address is None:
        return None
    host, _ = _host_and_port(address, what="--dashboard", example=DEFAULT_DASHBOARD)
    if is_loopback(host):
        return None
    where = "on every network interface" if host in ("", "0.0.0.0", "::") else f"on {host}, beyond this machine"
    return (f"the dashboard listens {where} ({address}): anyone who can reach this machine sees the sweep's tasks "
            f"and workers without a password; give --dashboard 127.0.0.1:PORT to keep it on this machine.")


def split_scheduler_address(address: str) -> tuple[str, str, int]:
    """``(scheme, host, port)`` of a scheduler address; ``HOST:PORT`` alone is ``tcp``, as for Dask.

    Examples
    --------
    >>> from sss_core.sweep.network import split_scheduler_address
    >>> split_scheduler_address("tls://node7:8786"), split_scheduler_address("127.0.0.1:8786")
    (('tls', 'node7', 8786), ('tcp', '127.0.0.1', 8786))
    >>> split_scheduler_address("tcp://[::1]:8786")
    ('tcp', '::1', 8786)
    """
    text = address.strip()
    scheme, separator, rest = text.partition("://")
    if not separator:
        scheme, rest = "tcp", text
    scheme = scheme.lower()
    if scheme not in SCHEMES:
        raise SSSInputError(f"The scheduler address '{address}' is neither tcp:// nor tls://; give "
                            "tcp://HOST:PORT or, encrypted, tls://HOST:PORT.")
    example = f"{scheme}://HOST:8786"
    if not rest or "/" in rest or "@" in rest:
        raise SSSInputError(f"'{address}' is not a scheduler address; give one such as {example}.")
    host, port = _host_and_port(rest, what="The scheduler address", example=example)
    if not host or port == 0:
        raise SSSInputError(f"The scheduler address '{address}' needs a host and a port; give one such as "
                            f"{example}.")
    return scheme, host, port


@dataclass(frozen=True)
class SchedulerConnection:
    """How :func:`sss_core.sweep.run.connect` reaches a scheduler: its address, Dask's ``Security``, notes to print.

    Parameters
    ----------
    address : str
        With its scheme (``tcp://`` or ``tls://``).
    security : distributed.security.Security
        TLS files and ``require_encryption``; Dask's configuration for a ``tcp://`` address.
    encrypted : bool
    notes : tuple of str
        One line each, for the person: that the traffic is unencrypted beyond this machine.
    """

    address: str
    security: Any
    encrypted: bool
    notes: tuple[str, ...] = ()


def _tls_file(option: str, given: str | os.PathLike[str] | None) -> tuple[str | None, str]:
    """The file for ``option`` (the command line's, else Dask's configuration's) and where it came from."""
    import dask

    if given is not None:
        return os.fspath(given), option
    key = TLS_CONFIG_KEYS[option]
    value = dask.config.get(key, default=None)
    return (str(value) if value else None), f"{key} (Dask's configuration)"


def _check_tls_files(ca_file: tuple[str, str], cert: tuple[str, str], key: tuple[str | None, str]) -> None:
    """Load the CA, the certificate and its key as the connection will; one sentence naming a bad one."""
    for path, source in (ca_file, cert, key):
        if path is None:
            continue
        if not os.path.isfile(path):
            state = "is a folder" if os.path.isdir(path) else "does not exist"
            raise SSSInputError(f"The TLS file '{path}' given as {source} {state}; give the PEM file of the "
                                "cluster's certificate authority, certificate or key.")
        if not os.access(path, os.R_OK):
            raise SSSInputError(f"The TLS file '{path}' given as {source} cannot be read; check its permissions.")
    try:
        context = ssl.create_default_context(ssl.Purpose.SERVER_AUTH, cafile=ca_file[0])
    except (ssl.SSLError, ValueError, OSError) as error:
        raise SSSInputError(f"'{ca_file[0]}' given as {ca_file[1]} is not a PEM certificate of a certificate "
                            f"authority ({error}); give the CA file the cluster's certificates are signed with."
                            ) from None
    try:
        context.load_cert_chain(cert[0], key[0])
    except (ssl.SSLError, ValueError, OSError) as error:
        if "KEY_VALUES_MISMATCH" in str(error) or "key values mismatch" in str(error):
            raise SSSInputError(f"The key '{key[0]}' given as {key[1]} is not the key of the certificate "
                                f"'{cert[0]}' ({cert[1]}); give the key it was made with.") from None
        files = f"'{cert[0]}' ({cert[1]})" + (f" with the key '{key[0]}' ({key[1]})" if key[0] else "")
        raise SSSInputError(f"The certificate {files} could not be loaded ({error}); give a PEM certificate and "
                            "its unencrypted PEM key (--tls-key, unless the key is in the certificate's file)."
                            ) from None


def scheduler_connection(address: str, *, tls_ca_file: str | os.PathLike[str] | None = None,
                         tls_cert: str | os.PathLike[str] | None = None,
                         tls_key: str | os.PathLike[str] | None = None) -> SchedulerConnection:
    """How to reach the scheduler at ``address``, its TLS files checked; nothing is connected here.

    Parameters
    ----------
    address : str
        ``tcp://HOST:PORT``, ``HOST:PORT`` or ``tls://HOST:PORT``.
    tls_ca_file, tls_cert, tls_key : path, optional
        ``--tls-ca-file``, ``--tls-cert``, ``--tls-key``; each one not given
        is read from Dask's configuration (:data:`TLS_CONFIG_KEYS`). Only
        for ``tls://``.

    Returns
    -------
    SchedulerConnection

    Raises
    ------
    SSSInputError
        An address that is not one, TLS files with ``tcp://``, ``tls://``
        without a CA and a certificate, or a file that is missing, not PEM,
        or a key that is not the certificate's.

    Examples
    --------
    >>> from sss_core.sweep.network import scheduler_connection
    >>> local = scheduler_connection("tcp://127.0.0.1:8786")
    >>> local.address, local.encrypted, local.notes
    ('tcp://127.0.0.1:8786', False, ())
    >>> print(scheduler_connection("node7:8786").notes[0])
    the scheduler tcp://node7:8786 is not on this machine and tcp:// is unencrypted: the cases, their results and the workers' traffic cross the network in the clear; use tls:// (--tls-ca-file, --tls-cert, --tls-key) or an SSH tunnel.
    """
    from distributed.security import Security

    scheme, host, _ = split_scheduler_address(address)
    text = address.strip()
    full = text if "://" in text else f"{scheme}://{text}"
    given = {"--tls-ca-file": tls_ca_file, "--tls-cert": tls_cert, "--tls-key": tls_key}
    named = [option for option, value in given.items() if value is not None]
    if not SCHEMES[scheme]:
        if named:
            raise SSSInputError(f"{', '.join(named)} given, but the scheduler address '{address}' is plain tcp://; "
                                "give tls://HOST:PORT for a TLS cluster, or leave the TLS files out.")
        try:
            security = Security()
        except (ValueError, TypeError, ImportError) as error:
            raise SSSInputError(f"Dask's TLS configuration could not be read ({error}); check "
                                "distributed.comm.tls in its configuration files.") from None
        if security.require_encryption:
            raise SSSInputError(f"Dask's configuration requires encryption (distributed.comm.require-encryption), but "
                                f"'{address}' is plain tcp://; give tls://HOST:PORT.")
        notes: tuple[str, ...] = ()
        if not is_loopback(host):
            notes = (f"the scheduler {full} is not on this machine and tcp:// is unencrypted: the cases, their "
                     "results and the workers' traffic cross the network in the clear; use tls:// "
                     "(--tls-ca-file, --tls-cert, --tls-key) or an SSH tunnel.",)
        return SchedulerConnection(full, security, encrypted=False, notes=notes)
    (ca_path, ca_source), (cert_path, cert_source) = _tls_file("--tls-ca-file", tls_ca_file), _tls_file(
        "--tls-cert", tls_cert)
    key = _tls_file("--tls-key", tls_key)
    if ca_path is None or cert_path is None:
        missing = [option for option, path in (("--tls-ca-file", ca_path), ("--tls-cert", cert_path)) if path is None]
        raise SSSInputError(f"The scheduler '{address}' uses TLS, which needs {' and '.join(missing)} (the files of "
                            "dask worker: the cluster's CA and a certificate signed by it, with --tls-key), or "
                            f"{' and '.join(TLS_CONFIG_KEYS[m] for m in missing)} in Dask's configuration.")
    _check_tls_files((ca_path, ca_source), (cert_path, cert_source), key)
    try:
        security = Security(require_encryption=True, tls_ca_file=ca_path, tls_client_cert=cert_path,
                            tls_client_key=key[0])
    except (ValueError, TypeError, ImportError) as error:
        raise SSSInputError(f"Dask's TLS configuration could not be read ({error}); check "
                            "distributed.comm.tls in its configuration files.") from None
    return SchedulerConnection(full, security, encrypted=True)
