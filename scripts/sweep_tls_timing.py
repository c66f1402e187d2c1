"""Time ``sss sweep`` on hand-started Dask clusters over plain tcp:// and over tls://, alternating; print the figures.

    python scripts/sweep_tls_timing.py                                  # examples/sweep_small.toml, 2 workers, 3 rounds
    python scripts/sweep_tls_timing.py SPEC.toml --workers 4 --rounds 5

Both clusters run on this machine, on 127.0.0.1 only: a ``dask scheduler``
and a ``dask worker --nworkers N --nthreads 1`` each, the TLS one with a
self-signed certificate made here by the ``openssl`` command (CA, scheduler,
worker and client alike). One sweep first warms each cluster's workers and
the project's cache (``SSS_CACHE_DIR`` in a temporary folder, shared by
both), so that the rounds time the cases and their traffic, not fTetWild's
or Mitsuba's first runs. Each round runs the spec into a fresh folder on one
cluster, then on the other (the order alternates), and the wall time of the
whole ``sss sweep`` command is printed, with the machine's load average.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def self_signed(folder: Path) -> list[str]:
    cert, key = folder / "cert.pem", folder / "key.pem"
    subprocess.run(["openssl", "req", "-x509", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes",
                    "-keyout", str(key), "-out", str(cert), "-days", "1", "-subj", "/CN=sss-sweep-timing"],
                   check=True, capture_output=True, timeout=60)
    return ["--tls-ca-file", str(cert), "--tls-cert", str(cert), "--tls-key", str(key)]


@contextlib.contextmanager
def cluster(folder: Path, workers: int, tls: list[str], environment: dict[str, str]) -> Iterator[str]:
    folder.mkdir()
    scheduler_file = folder / "scheduler.json"
    dask = [sys.executable, "-m", "dask"]
    processes = []
    try:
        with (folder / "scheduler.log").open("wb") as log:
            processes.append(subprocess.Popen(
                [*dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--dashboard-address", "127.0.0.1:0",
                 "--scheduler-file", str(scheduler_file), "--idle-timeout", "1800",
                 *(["--protocol", "tls"] if tls else []), *tls], stdout=log, stderr=subprocess.STDOUT,
                env=environment))
        deadline = time.monotonic() + 120
        while not scheduler_file.exists():
            if time.monotonic() > deadline or processes[0].poll() is not None:
                sys.exit(f"the scheduler did not start; see {folder / 'scheduler.log'}")
            time.sleep(0.2)
        time.sleep(0.5)  # the file is written whole, but give it its moment
        address = str(json.loads(scheduler_file.read_text())["address"])
        with (folder / "worker.log").open("wb") as log:
            processes.append(subprocess.Popen(
                [*dask, "worker", "--scheduler-file", str(scheduler_file), "--nworkers", str(workers),
                 "--nthreads", "1", "--host", "127.0.0.1", "--no-dashboard", "--death-timeout", "120", *tls],
                stdout=log, stderr=subprocess.STDOUT, env=environment))
        yield address
    finally:
        for process in reversed(processes):
            process.terminate()
            try:
                process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                process.kill()


def sweep(spec: str, out: Path, address: str, tls: list[str], environment: dict[str, str]) -> float:
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "sss_core.commands.cli", "sweep", spec, "--out", str(out), "--scheduler",
                           address, *tls, "--no-progress", "--connect-timeout", "60"], capture_output=True,
                          text=True, timeout=1800, env=environment)
    seconds = time.perf_counter() - start
    if done.returncode != 0 or "failed 0" not in done.stdout:
        sys.exit(f"the sweep on {address} failed:\n{done.stdout}\n{done.stderr}")
    return seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("spec", nargs="?", default=str(ROOT / "examples" / "sweep_small.toml"))
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    if shutil.which("openssl") is None:
        sys.exit("the openssl command makes the certificate; install it")
    with tempfile.TemporaryDirectory(prefix="sss-sweep-tls-") as scratch:
        folder = Path(scratch)
        environment = {**os.environ, "SSS_CACHE_DIR": str(folder / "cache"),
                       "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
        tls = self_signed(folder)
        with cluster(folder / "plain", args.workers, [], environment) as plain, \
                cluster(folder / "tls", args.workers, tls, environment) as encrypted:
            kinds = {"tcp": (plain, []), "tls": (encrypted, tls)}
            for kind, (address, files) in kinds.items():
                seconds = sweep(args.spec, folder / f"warm-{kind}", address, files, environment)
                print(f"warm-up {kind}: {seconds:.1f} s ({address})", flush=True)
            times: dict[str, list[float]] = {"tcp": [], "tls": []}
            for round_ in range(args.rounds):
                order = ("tcp", "tls") if round_ % 2 == 0 else ("tls", "tcp")
                for kind in order:
                    address, files = kinds[kind]
                    seconds = sweep(args.spec, folder / f"{kind}-{round_}", address, files, environment)
                    times[kind].append(seconds)
                    print(f"round {round_ + 1} {kind}: {seconds:.1f} s  (load {os.getloadavg()[0]:.1f})", flush=True)
    for kind, values in times.items():
        print(f"{kind}: median {sorted(values)[len(values) // 2]:.1f} s of {', '.join(f'{v:.1f}' for v in values)}")


if __name__ == "__main__":
    main()
