"""Sweeps on a real dask.distributed cluster: a scheduler and two worker processes on
loopback, one worker killed by its pid mid-sweep — every case ends in the store exactly once and
the merged dataset equals a serial run."""

import os
import signal
import socket
import subprocess
import sys
import time

import numpy as np
import pytest
import xarray as xr

from test_faults import SWEEP, folder, railvib_cli  # noqa: F401 (folder: the case file fixture)

pytest.importorskip("distributed")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def cluster(tmp_path):
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    procs = [subprocess.Popen([sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"], cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)]
    deadline = time.time() + 60
    while time.time() < deadline:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=0.5).close()
            break
        except OSError:
            time.sleep(0.2)
    workers = [
        subprocess.Popen([sys.executable, "-m", "dask", "worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard", "--name", f"w{k}"], cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
        for k in range(2)
    ]
    procs += workers
    from distributed import Client

    with Client(address, timeout="30s") as c:
        c.wait_for_workers(2, timeout=60)
    yield address, workers
    for p in procs:
        if p.poll() is None:
            p.kill()
        p.wait(timeout=30)


def test_a_worker_killed_mid_sweep_loses_no_case(cluster, folder):
    tmp_path = folder
    address, workers = cluster
    serial = railvib_cli([*SWEEP, "--out", "serial.nc", "--scheduler", "threads"], tmp_path)
    assert serial.returncode == 0, serial.stderr
    proc = subprocess.Popen([sys.executable, "-m", "railvib", *SWEEP, "--out", "dask.nc", "--scheduler", address], cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    store = tmp_path / "dask.cases"
    deadline = time.time() + 120
    while len(list(store.glob("case-*.nc"))) < 2 and time.time() < deadline:
        time.sleep(0.01)
    os.kill(workers[0].pid, signal.SIGKILL)  # a worker dies mid-sweep, its case with it
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    assert "the Dask cluster at" in err
    # every case once, and the merged dataset equals the serial run's
    assert len(list(store.glob("case-*.nc"))) == 8
    a, b = xr.load_dataset(tmp_path / "serial.nc"), xr.load_dataset(tmp_path / "dask.nc")
    for name in a.data_vars:
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)


def test_an_unreachable_scheduler_is_a_clear_error(folder):
    tmp_path = folder
    proc = railvib_cli([*SWEEP, "--out", "x.nc", "--scheduler", f"tcp://127.0.0.1:{free_port()}"], tmp_path)
    assert proc.returncode == 2 and "no Dask scheduler answers there" in proc.stderr and "Traceback" not in proc.stderr


@pytest.mark.parametrize("greeting", [b"HTTP/1.1 400 Bad Request\r\n\r\n", b""])
def test_an_address_where_something_else_answers_is_a_clear_error(greeting, folder):
    """A server on loopback that speaks another protocol (it greets with HTTP) or says nothing:
    refused by name within seconds, no traceback, no exabyte allocation."""
    import threading

    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(4)
    port = srv.getsockname()[1]
    stop = threading.Event()

    def serve():
        srv.settimeout(0.2)
        while not stop.is_set():
            try:
                conn, _ = srv.accept()
            except OSError:
                continue
            if greeting:
                conn.sendall(greeting)
            stop.wait(8.0)  # hold the connection open, as a server waiting for a request
            conn.close()

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        proc = railvib_cli([*SWEEP, "--out", "x.nc", "--scheduler", f"tcp://127.0.0.1:{port}"], folder, timeout=120)
    finally:
        stop.set()
        thread.join(10)
        srv.close()
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    assert ("not as a Dask scheduler" in proc.stderr) if greeting else ("says nothing" in proc.stderr), proc.stderr
