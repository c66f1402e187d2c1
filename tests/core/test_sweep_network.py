"""``sss sweep`` on the network: what a local sweep listens on, and real ``dask scheduler`` / ``dask worker`` processes.

Only loopback is used: every process here binds and connects to 127.0.0.1.
The address of another machine appears only where nothing connects (the
classification is a pure function, and the command's note is printed before
a missing spec stops it).

The hand-started cluster is the README's path: ``python -m dask scheduler``
writes its address to a scheduler file, ``python -m dask worker`` (one
process, one thread) joins it, and ``sss sweep --scheduler`` runs in a
process of its own, under a time limit, so that a worker that never joins
cannot hang the suite. The TLS cluster uses a self-signed certificate made
here with the ``openssl`` command as CA, scheduler, worker and client
certificate alike (Dask checks the chain, not the host name); a second one,
of a stranger, is refused.

Bad input covered (one sentence each, exit code 2, nothing written): a
scheduler address that is not one or not tcp:// or tls://; TLS files with
tcp://, or with no scheduler; tls:// without a CA or a certificate (neither
given nor in Dask's configuration); a missing TLS file, a folder, a file that
is not PEM, a key that is not the certificate's, a missing file named by
Dask's configuration; plain tcp:// where Dask's configuration requires
encryption; --dashboard with --scheduler, or not HOST:PORT; --workers with
--scheduler; tcp:// to a TLS scheduler, tls:// to a plain one, and a
certificate the cluster's CA did not sign.
"""

from __future__ import annotations

import contextlib
import ipaddress
import json
import os
import shutil
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq
import pytest

from sss_core.commands.cli import main
from sss_core.errors import SSSInputError
from sss_core.sweep.network import (
    DEFAULT_DASHBOARD,
    dashboard_address,
    dashboard_note,
    is_loopback,
    scheduler_connection,
    split_scheduler_address,
)

from ..refusals import assert_one_sentence_refusal

ROOT = Path(__file__).resolve().parents[2]
OPENSSL = shutil.which("openssl")
needs_openssl = pytest.mark.skipif(OPENSSL is None, reason="the openssl command makes the test's certificates")
#: Seconds any one wait of these tests may take: a scheduler's file, a worker joining, a whole sweep.
START_TIMEOUT_S, SWEEP_TIMEOUT_S = 120.0, 420.0
SPEC = """
[scene]
size_mm = 20
model = "sphere"
[axes]
resolution = [8]
[compare]
methods = ["dijkstra"]
reference = "dipole"
width = 24
height = 18
"""


def write_spec(folder: Path) -> Path:
    spec = folder / "spec.toml"
    spec.write_text(SPEC)
    return spec


def one_line_error(capsys: pytest.CaptureFixture[str], argv: list[str]) -> str:
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("sss: "), err
    assert_one_sentence_refusal(err)
    return err


# ---------------------------------------------------------------- addresses, as pure functions


@pytest.mark.parametrize(("host", "loopback"), [
    ("127.0.0.1", True), ("127.255.0.9", True), ("::1", True), ("[::1]", True), ("::ffff:127.0.0.1", True),
    ("LOCALHOST", True), ("localhost.", True), ("a.b.localhost", True),
    ("", False), ("0.0.0.0", False), ("::", False), ("192.168.1.20", False), ("::ffff:10.0.0.1", False),
    ("fe80::1", False), ("localhost.example.org", False), ("127.0.0.1.nip.io", False), ("node7", False),
])
def test_loopback_is_told_by_the_name_alone(host: str, loopback: bool) -> None:
    assert is_loopback(host) is loopback


@pytest.mark.parametrize(("address", "match"), [
    ("ws://node7:8786", r"neither tcp:// nor tls://"),
    ("ucx://node7:8786", r"neither tcp:// nor tls://"),
    ("tcp://node7", r"is not HOST:PORT"),
    ("tls://node7:port", r"is not HOST:PORT"),
    ("tcp://node7:70000", r"port from 0 to 65535"),
    ("tcp://:8786", r"needs a host and a port"),
    ("tcp://node7:0", r"needs a host and a port"),
    ("tcp://::1:8786", r"IPv6 host without brackets"),
    ("tcp://node7:8786/path", r"is not a scheduler address"),
    ("tls://", r"is not a scheduler address"),
])
def test_a_scheduler_address_that_is_not_one_is_one_sentence(address: str, match: str) -> None:
    with pytest.raises(SSSInputError, match=match):
        split_scheduler_address(address)


def test_plain_tcp_beyond_this_machine_is_noted_and_loopback_or_tls_is_not(certificates: dict[str, Path]) -> None:
    for address in ("tcp://127.0.0.1:8786", "localhost:8786", "tcp://[::1]:8786"):
        connection = scheduler_connection(address)
        assert not connection.encrypted and connection.notes == ()
    for address in ("tcp://192.168.1.20:8786", "node7.cluster:8786", "tcp://[2001:db8::5]:8786"):
        connection = scheduler_connection(address)
        assert connection.address.startswith("tcp://") and not connection.encrypted
        assert len(connection.notes) == 1 and "unencrypted" in connection.notes[0], connection.notes
    encrypted = scheduler_connection("tls://192.168.1.20:8786", tls_ca_file=certificates["ca"],
                                     tls_cert=certificates["cert"], tls_key=certificates["key"])
    assert encrypted.encrypted and encrypted.notes == () and encrypted.security.require_encryption
    assert encrypted.security.tls_client_cert == str(certificates["cert"])
    assert encrypted.security.get_connection_args("client")["ssl_context"] is not None


@pytest.mark.parametrize(("value", "address", "noted"), [
    (None, DEFAULT_DASHBOARD, False), ("off", None, False), ("OFF", None, False), ("none", None, False),
    ("127.0.0.1:8787", "127.0.0.1:8787", False), ("[::1]:0", "[::1]:0", False), ("localhost:0", "localhost:0", False),
    (":8787", ":8787", True), ("0.0.0.0:8787", "0.0.0.0:8787", True), ("[::]:8787", "[::]:8787", True),
])
def test_the_dashboard_address_and_its_note(value: str | None, address: str | None, noted: bool) -> None:
    assert dashboard_address(value) == address
    note = dashboard_note(address)
    assert (note is not None) is noted and (note is None or "without a password" in note)


@pytest.mark.parametrize("value", ["8787", "127.0.0.1:", "127.0.0.1:http", "::1:8787", "[::1:8787", "h:65536"])
def test_a_dashboard_address_that_is_not_one_is_one_sentence(value: str) -> None:
    with pytest.raises(SSSInputError, match="--dashboard"):
        dashboard_address(value)


# ---------------------------------------------------------------- TLS files


def self_signed(folder: Path, name: str) -> tuple[Path, Path]:
    """A self-signed certificate and its key, made by the openssl command (an EC key: quick to make)."""
    cert, key = folder / f"{name}-cert.pem", folder / f"{name}-key.pem"
    assert OPENSSL is not None
    subprocess.run([OPENSSL, "req", "-x509", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes",
                    "-keyout", str(key), "-out", str(cert), "-days", "2", "-subj", f"/CN={name}",
                    "-addext", "subjectAltName=IP:127.0.0.1"], check=True, capture_output=True, timeout=60)
    return cert, key


@pytest.fixture(scope="module")
def certificates(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    if OPENSSL is None:
        pytest.skip("the openssl command makes the test's certificates")
    folder = tmp_path_factory.mktemp("tls")
    cert, key = self_signed(folder, "sss-sweep-cluster")
    stranger_cert, stranger_key = self_signed(folder, "stranger")
    return {"ca": cert, "cert": cert, "key": key, "stranger_cert": stranger_cert, "stranger_key": stranger_key}


def test_bad_tls_files_are_one_sentence_naming_the_file_and_its_option(tmp_path: Path,
                                                                       certificates: dict[str, Path]) -> None:
    import dask

    address = "tls://127.0.0.1:8786"
    good = {"tls_ca_file": certificates["ca"], "tls_cert": certificates["cert"], "tls_key": certificates["key"]}
    not_pem = tmp_path / "notes.txt"
    not_pem.write_text("not a certificate\n")
    cases: list[tuple[dict[str, Any], str]] = [
        ({**good, "tls_ca_file": tmp_path / "none.pem"}, r"none\.pem' given as --tls-ca-file does not exist"),
        ({**good, "tls_cert": tmp_path}, r"given as --tls-cert is a folder"),
        ({**good, "tls_ca_file": not_pem}, r"notes\.txt' given as --tls-ca-file is not a PEM certificate"),
        ({**good, "tls_cert": not_pem}, r"notes\.txt' \(--tls-cert\).*could not be loaded"),
        ({**good, "tls_key": certificates["stranger_key"]}, r"stranger-key\.pem' given as --tls-key is not the key"),
        ({"tls_cert": certificates["cert"]}, r"uses TLS, which needs --tls-ca-file \(.*distributed\.comm\.tls\.ca-file"),
        ({}, r"needs --tls-ca-file and --tls-cert"),
    ]
    for options, match in cases:
        with pytest.raises(SSSInputError, match=match):
            scheduler_connection(address, **options)
    with pytest.raises(SSSInputError, match=r"--tls-ca-file, --tls-cert, --tls-key given, but .* is plain tcp://"):
        scheduler_connection("tcp://127.0.0.1:8786", **good)

    # What the command line leaves out comes from Dask's configuration, and its sentences name the key.
    configured = {"distributed.comm.tls.ca-file": str(certificates["ca"]),
                  "distributed.comm.tls.client.cert": str(certificates["cert"]),
                  "distributed.comm.tls.client.key": str(certificates["key"])}
    with dask.config.set(configured):
        connection = scheduler_connection(address)
        assert connection.encrypted and connection.security.tls_ca_file == str(certificates["ca"])
    with dask.config.set({**configured, "distributed.comm.tls.client.key": str(tmp_path / "gone.pem")}):
        with pytest.raises(SSSInputError, match=r"gone\.pem' given as distributed\.comm\.tls\.client\.key \(Dask's "
                                                r"configuration\) does not exist"):
            scheduler_connection(address)
        assert scheduler_connection(address, tls_key=certificates["key"]).encrypted  # the command line wins
    with dask.config.set({"distributed.comm.require-encryption": True}):
        with pytest.raises(SSSInputError, match=r"requires encryption"):
            scheduler_connection("tcp://127.0.0.1:8786")


def test_the_command_checks_where_it_runs_before_the_spec_and_connects_to_nothing(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], certificates: dict[str, Path]) -> None:
    missing_spec, out = str(tmp_path / "none.toml"), tmp_path / "out"
    # Another machine over plain tcp://: the note, then the missing spec stops the command before any connection.
    assert main(["sweep", missing_spec, "--out", str(out), "--scheduler", "tcp://192.0.2.1:8786"]) == 2
    note, refusal = capsys.readouterr().err.splitlines()
    assert note.startswith("note: the scheduler tcp://192.0.2.1:8786 is not on this machine and tcp:// is "
                           "unencrypted") and "does not exist" in refusal
    assert_one_sentence_refusal(refusal, value="none.toml")
    assert "does not exist" in one_line_error(capsys, ["sweep", missing_spec, "--out", str(out), "--scheduler",
                                                       "tcp://127.0.0.1:8786"])  # loopback: no note
    assert "does not exist" in one_line_error(capsys, ["sweep", missing_spec, "--out", str(out), "--scheduler",
                                                       "tls://192.0.2.1:8786", "--tls-ca-file",
                                                       str(certificates["ca"]), "--tls-cert",
                                                       str(certificates["cert"]), "--tls-key",
                                                       str(certificates["key"])])  # encrypted: no note
    refusals = [
        (["--scheduler", "tls://127.0.0.1:8786", "--tls-ca-file", str(tmp_path / "ca.pem"), "--tls-cert",
          str(certificates["cert"])], "given as --tls-ca-file does not exist"),
        (["--tls-cert", str(certificates["cert"])], "--tls-cert is for a TLS scheduler"),
        (["--scheduler", "tcp://127.0.0.1:8786", "--dashboard", "127.0.0.1:0"], "--dashboard is for the cluster on "
                                                                                 "this machine"),
        (["--scheduler", "tcp://127.0.0.1:8786", "--workers", "2"], "not both"),
        (["--dashboard", "127.0.0.1:99999"], "--dashboard '127.0.0.1:99999' is not HOST:PORT"),
        (["--scheduler", "wss://127.0.0.1:8786"], "neither tcp:// nor tls://"),
    ]
    for options, match in refusals:  # refused before the spec (which is missing) is read
        assert match in one_line_error(capsys, ["sweep", missing_spec, "--out", str(out), *options])
    assert not out.exists()
    # :8787 asks for every interface: said so, then the missing spec stops it before anything listens.
    assert main(["sweep", missing_spec, "--out", str(out), "--dashboard", ":8787"]) == 2
    assert capsys.readouterr().err.startswith("note: the dashboard listens on every network interface (:8787)")


# ---------------------------------------------------------------- a local sweep's sockets


def listening(pid: int) -> set[tuple[str, int]]:
    """The (address, port) of every TCP socket process ``pid`` listens on."""
    import psutil

    return {(c.laddr.ip, c.laddr.port) for c in psutil.Process(pid).net_connections(kind="inet")
            if c.status == psutil.CONN_LISTEN}


@pytest.mark.slow
@pytest.mark.parametrize("dashboard", [None, "off"])
def test_nothing_of_a_local_sweep_listens_beyond_loopback(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                          monkeypatch: pytest.MonkeyPatch,
                                                          dashboard: str | None) -> None:
    from sss_core.sweep import run as run_module

    seen: dict[str, Any] = {}
    run_plan = run_module._run_plan

    def look_while_it_runs(client: Any, *args: Any) -> None:  # the cluster is up and the cases are about to go
        cluster = client.cluster
        seen["sweep"] = listening(os.getpid())
        seen["workers"] = {name: listening(nanny.process.pid) for name, nanny in cluster.workers.items()}
        seen["scheduler"] = int(client.scheduler.address.rsplit(":", 1)[1])
        seen["nannies"] = {nanny.port for nanny in cluster.workers.values()}
        seen["worker_ports"] = {int(w.rsplit(":", 1)[1]) for w in client.scheduler_info()["workers"]}
        seen["http"] = cluster.scheduler.http_server.port
        run_plan(client, *args)

    monkeypatch.setattr(run_module, "_run_plan", look_while_it_runs)
    argv = ["sweep", str(write_spec(tmp_path)), "--out", str(tmp_path / "out"), "--workers", "1",
            "--no-progress"] + ([] if dashboard is None else ["--dashboard", dashboard])
    assert main(argv) == 0
    printed = capsys.readouterr().out
    everything = seen["sweep"] | {socket for sockets in seen["workers"].values() for socket in sockets}
    assert everything and all(ipaddress.ip_address(host).is_loopback for host, _ in everything), everything
    ours = {port for _, port in seen["sweep"]}
    assert {seen["scheduler"], *seen["nannies"]} <= ours  # the scheduler and the nannies are in this process
    assert seen["worker_ports"] <= {port for sockets in seen["workers"].values() for _, port in sockets}
    if dashboard is None:
        assert seen["http"] in ours
        assert f"sweep: the Dask dashboard is at http://127.0.0.1:{seen['http']}/status\n" in printed
    else:
        assert seen["http"] not in ours and "dashboard" not in printed  # closed, and not announced
    assert [r["status"] for r in pq.read_table(tmp_path / "out" / "results.parquet").to_pylist()] == ["done"] * 2


# ---------------------------------------------------------------- dask scheduler and dask worker, started by hand


def _stop(process: subprocess.Popen[bytes]) -> None:
    if process.poll() is None:
        process.terminate()
        try:
            process.wait(timeout=20)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait(timeout=20)


@contextlib.contextmanager
def hand_started_cluster(folder: Path, tls: dict[str, Path] | None) -> Iterator[str]:
    """``dask scheduler`` and a ``dask worker`` of one process and one thread, on 127.0.0.1; their address."""
    import dask
    from distributed import Client
    from distributed.security import Security

    folder.mkdir()
    scheduler_file = folder / "scheduler.json"
    files = [] if tls is None else ["--tls-ca-file", str(tls["ca"]), "--tls-cert", str(tls["cert"]),
                                    "--tls-key", str(tls["key"])]
    environment = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    dask_command = [sys.executable, "-m", "dask"]
    processes: list[subprocess.Popen[bytes]] = []
    logs = [folder / "scheduler.log", folder / "worker.log"]

    def tails() -> str:
        return "\n".join(log.read_text(errors="replace")[-2000:] for log in logs if log.exists())

    try:
        with logs[0].open("wb") as log:
            processes.append(subprocess.Popen(
                [*dask_command, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                 "--dashboard-address", "127.0.0.1:0", "--scheduler-file", str(scheduler_file),
                 "--idle-timeout", "900", *([] if tls is None else ["--protocol", "tls"]), *files],
                stdout=log, stderr=subprocess.STDOUT, env=environment, cwd=folder))
        deadline = time.monotonic() + START_TIMEOUT_S
        address = None
        while address is None:
            if processes[0].poll() is not None or time.monotonic() > deadline:
                pytest.fail(f"dask scheduler did not start:\n{tails()}")
            with contextlib.suppress(OSError, ValueError, KeyError):
                address = str(json.loads(scheduler_file.read_text())["address"])
            time.sleep(0.2)
        with logs[1].open("wb") as log:
            processes.append(subprocess.Popen(
                [*dask_command, "worker", "--scheduler-file", str(scheduler_file), "--nworkers", "1", "--nthreads",
                 "1", "--host", "127.0.0.1", "--no-dashboard", "--death-timeout", "120", *files],
                stdout=log, stderr=subprocess.STDOUT, env=environment, cwd=folder))
        security = Security() if tls is None else Security(
            require_encryption=True, tls_ca_file=str(tls["ca"]), tls_client_cert=str(tls["cert"]),
            tls_client_key=str(tls["key"]))
        with dask.config.set({"distributed.comm.timeouts.connect": "30s"}), Client(
                address, security=security, timeout=30) as client:
            try:
                client.wait_for_workers(1, timeout=START_TIMEOUT_S)
            except TimeoutError:
                pytest.fail(f"dask worker did not join:\n{tails()}")
        yield address
    finally:
        for process in reversed(processes):
            _stop(process)


def sweep_process(argv: list[str], variables: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    """``sss sweep`` in a process of its own, under a time limit, with ``variables`` added to its environment."""
    environment = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
                   **(variables or {})}
    return subprocess.run([sys.executable, "-m", "sss_core.commands.cli", "sweep", *argv, "--no-progress"], text=True,
                          capture_output=True, timeout=SWEEP_TIMEOUT_S, env=environment, cwd=ROOT)


def check_table(out: Path, scheme: str) -> None:
    """The sweep's one case (two rows: the method and its reference) done by the hand-started worker."""
    rows = pq.read_table(out / "results.parquet").to_pylist()
    assert [(r["method"], r["status"], r["resolution"]) for r in rows] == [("dijkstra", "done", 8),
                                                                          ("dipole", "done", 8)]
    assert all(r["worker"].startswith(f"{scheme}://127.0.0.1:") for r in rows), {r["worker"] for r in rows}
    assert all(0 < r["relative_rmse"] < 2 for r in rows if r["method"] == "dijkstra")


@pytest.mark.slow
def test_a_sweep_on_hand_started_dask_scheduler_and_worker_over_tcp(tmp_path: Path,
                                                                    capsys: pytest.CaptureFixture[str],
                                                                    certificates: dict[str, Path]) -> None:
    spec = write_spec(tmp_path)
    with hand_started_cluster(tmp_path / "cluster", tls=None) as address:
        assert address.startswith("tcp://127.0.0.1:")
        done = sweep_process([str(spec), "--out", str(tmp_path / "out"), "--scheduler", address])
        assert done.returncode == 0 and "computed 1, read back 0, failed 0" in done.stdout, done.stderr
        assert "note:" not in done.stderr  # loopback: nothing to say about encryption
        check_table(tmp_path / "out", "tcp")

        mismatch = tmp_path / "tls-to-plain"
        message = one_line_error(capsys, ["sweep", str(spec), "--out", str(mismatch), "--scheduler",
                                          address.replace("tcp://", "tls://"), "--connect-timeout", "5",
                                          "--tls-ca-file", str(certificates["ca"]), "--tls-cert",
                                          str(certificates["cert"]), "--tls-key", str(certificates["key"])])
        assert "did not complete a TLS handshake" in message and not mismatch.exists()


@needs_openssl
@pytest.mark.slow
def test_a_sweep_on_hand_started_dask_scheduler_and_worker_over_tls(tmp_path: Path,
                                                                    capsys: pytest.CaptureFixture[str],
                                                                    certificates: dict[str, Path]) -> None:
    spec = write_spec(tmp_path)
    tls = ["--tls-ca-file", str(certificates["ca"]), "--tls-cert", str(certificates["cert"]), "--tls-key",
           str(certificates["key"])]
    with hand_started_cluster(tmp_path / "cluster", tls=certificates) as address:
        assert address.startswith("tls://127.0.0.1:")
        done = sweep_process([str(spec), "--out", str(tmp_path / "out"), "--scheduler", address, *tls])
        assert done.returncode == 0 and "computed 1, read back 0, failed 0" in done.stdout, done.stderr
        check_table(tmp_path / "out", "tls")

        # The same files from Dask's configuration (its environment variables), with none on the command line.
        configured = {"DASK_DISTRIBUTED__COMM__TLS__CA_FILE": str(certificates["ca"]),
                      "DASK_DISTRIBUTED__COMM__TLS__CLIENT__CERT": str(certificates["cert"]),
                      "DASK_DISTRIBUTED__COMM__TLS__CLIENT__KEY": str(certificates["key"])}
        done = sweep_process([str(spec), "--out", str(tmp_path / "configured"), "--scheduler", address], configured)
        assert done.returncode == 0 and "computed 1, read back 0, failed 0" in done.stdout, done.stderr
        check_table(tmp_path / "configured", "tls")

        wrong = [
            ([address.replace("tls://", "tcp://")], "closed the connection"),
            ([address, "--tls-ca-file", str(certificates["stranger_cert"]), "--tls-cert",
              str(certificates["stranger_cert"]), "--tls-key", str(certificates["stranger_key"])],
             "did not complete a TLS handshake"),
            ([address, "--tls-ca-file", str(certificates["ca"]), "--tls-cert", str(certificates["stranger_cert"]),
              "--tls-key", str(certificates["stranger_key"])], "did not complete a TLS handshake"),
        ]
        for options, match in wrong:
            out = tmp_path / "refused"
            message = one_line_error(capsys, ["sweep", str(spec), "--out", str(out), "--connect-timeout", "5",
                                              "--scheduler", *options])
            assert match in message and not out.exists(), message
