"""lc-eval on a real local Ray cluster, as a user's cluster is used: ``ray start --head``, then
``lc-eval --backend ray --ray-address``. The records equal those of a serial run, a worker
killed in the middle of a run costs nothing, and an address where no cluster answers is a
clear error at once.

The cluster is the test's own: ``ray start --block`` in a session of its own, on the loopback
address, with a temporary directory of its own; its processes are the members of that
session, and only they are ever signalled (never ``ray stop``, which stops every Ray cluster
of the machine)."""

from __future__ import annotations

import contextlib
import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("ray")

pytestmark = [pytest.mark.slow, pytest.mark.skipif(shutil.which("ray") is None, reason="needs the ray command")]

CASE = ["--env", "lc_envs/FrictionArm-v0", "--controller", "rigid-lc", "--controller", "friction-lc",
        "--episodes", "2", "--no-plots", "--no-floquet", "--quiet"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _members(session: int) -> list[int]:
    """Pids of the processes of a session (the cluster's: its head and everything it started)."""
    pids = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                if os.getsid(int(entry)) == session:
                    pids.append(int(entry))
            except (ProcessLookupError, PermissionError):
                pass
    return pids


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    port = _free_port()
    # a temporary directory of its own: the cluster's sessions and its address file
    # (ray_current_cluster, which a later ray.init() without an address would follow) stay there
    temp_dir = tmp_path_factory.mktemp("ray")
    # and a token of its own: Ray >= 2.5x starts a cluster only with token authentication, from
    # ~/.ray/auth_token unless RAY_AUTH_TOKEN_PATH names another file (older Rays ignore it)
    token = temp_dir / "auth_token"
    token.write_text(secrets.token_hex(32))
    token.chmod(0o600)
    environment = {**os.environ, "RAY_AUTH_TOKEN_PATH": str(token)}
    log = temp_dir / "head.log"
    with log.open("wb") as out:
        head = subprocess.Popen(["ray", "start", "--head", "--block", f"--port={port}", "--node-ip-address=127.0.0.1",
                                 f"--temp-dir={temp_dir}", "--num-cpus=2", "--disable-usage-stats",
                                 "--include-dashboard=false"],
                                stdout=out, stderr=subprocess.STDOUT, start_new_session=True, env=environment)
    session = os.getsid(head.pid)
    address = f"127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 180
        while b"Ray runtime started" not in log.read_bytes():  # what ray start prints once the cluster is up
            assert head.poll() is None and time.monotonic() < deadline, "the test's Ray cluster did not start"
            time.sleep(0.2)
        yield address, session, environment
    finally:
        with contextlib.suppress(ProcessLookupError):  # the head's group, as the head's own shutdown
            os.killpg(session, signal.SIGTERM)
        try:
            head.wait(timeout=5)
        except subprocess.TimeoutExpired:
            pass
        for pid in _members(session):  # what outlives a short grace: the cluster is the test's alone
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)


def _lc_eval(*args: str, **kwargs) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "eval.cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kwargs)


def _records(out) -> dict:
    lines = (out / "episodes.jsonl").read_text().splitlines()
    records = [json.loads(line) for line in lines]
    keys = [(r["case"], r["seed"]) for r in records]
    assert len(keys) == len(set(keys)), "a duplicated record"
    return {k: r["metrics"] for k, r in zip(keys, records, strict=True)}


def _ray_workers(session: int) -> list[int]:
    """Pids of the test cluster's worker processes running an episode (Ray names them after the
    task: the runner's remote function is a lambda), among the cluster's own processes."""
    workers = []
    for pid in _members(session):
        with contextlib.suppress(OSError):
            if b"ray::<lambda>" in Path(f"/proc/{pid}/cmdline").read_bytes():
                workers.append(pid)
    return workers


@pytest.mark.slow
def test_a_cluster_run_equals_a_serial_run_and_survives_a_killed_worker(cluster, tmp_path):
    address, session, environment = cluster
    env = '{"episode_seconds": 3.0}'
    serial = _lc_eval(*CASE, "--env-kwargs", env, "--out", str(tmp_path / "serial"))
    run = _lc_eval(*CASE, "--env-kwargs", env, "--backend", "ray", "--ray-address", address,
                   "--out", str(tmp_path / "ray"), env=environment)
    killed = None
    deadline = time.monotonic() + 120
    while killed is None and time.monotonic() < deadline and run.poll() is None:
        workers = _ray_workers(session)
        if workers:
            killed = workers[0]
            os.kill(killed, signal.SIGKILL)
        time.sleep(0.2)
    assert run.wait(timeout=600) == 0, run.stderr.read()
    assert serial.wait(timeout=600) == 0, serial.stderr.read()
    assert killed is not None, "no worker was seen running an episode"
    assert _records(tmp_path / "ray") == _records(tmp_path / "serial")


def test_an_address_without_a_cluster_is_a_clear_error_at_once(tmp_path):
    start = time.monotonic()
    run = _lc_eval(*CASE, "--backend", "ray", "--ray-address", f"127.0.0.1:{_free_port()}", "--out", str(tmp_path))
    assert run.wait(timeout=60) == 2
    assert "no Ray cluster answers there" in run.stderr.read() and time.monotonic() - start < 30
