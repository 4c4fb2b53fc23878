"""lc-eval on a real local Ray cluster, as a user's cluster is used: ``ray start --head``, then
``lc-eval --backend ray --ray-address``. The records equal those of a serial run, a worker
killed in the middle of a run costs nothing, and an address where no cluster answers is a
clear error at once."""

from __future__ import annotations

import json
import shutil
import socket
import subprocess
import sys
import time

import pytest

pytest.importorskip("ray")

pytestmark = [pytest.mark.slow, pytest.mark.skipif(shutil.which("ray") is None, reason="needs the ray command")]

CASE = ["--env", "lc_envs/FrictionArm-v0", "--controller", "rigid-lc", "--controller", "friction-lc",
        "--episodes", "2", "--no-plots", "--no-floquet", "--quiet"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def cluster():
    port = _free_port()
    subprocess.run(["ray", "start", "--head", f"--port={port}", "--num-cpus=2", "--disable-usage-stats",
                    "--include-dashboard=false"], check=True, capture_output=True, timeout=180)
    try:
        yield f"127.0.0.1:{port}"
    finally:
        subprocess.run(["ray", "stop", "--force"], capture_output=True, timeout=180)


def _lc_eval(*args: str, **kwargs) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "eval.cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kwargs)


def _records(out) -> dict:
    lines = (out / "episodes.jsonl").read_text().splitlines()
    records = [json.loads(line) for line in lines]
    keys = [(r["case"], r["seed"]) for r in records]
    assert len(keys) == len(set(keys)), "a duplicated record"
    return {k: r["metrics"] for k, r in zip(keys, records, strict=True)}


def _ray_workers() -> list[int]:
    """Pids of the cluster's worker processes running an episode (Ray names them after the task:
    the runner's remote function is a lambda)."""
    out = subprocess.run(["ps", "-eo", "pid=,args="], capture_output=True, text=True).stdout
    return [int(line.split()[0]) for line in out.splitlines() if "ray::<lambda>" in line]


def test_a_cluster_run_equals_a_serial_run_and_survives_a_killed_worker(cluster, tmp_path):
    env = '{"episode_seconds": 3.0}'
    serial = _lc_eval(*CASE, "--env-kwargs", env, "--out", str(tmp_path / "serial"))
    run = _lc_eval(*CASE, "--env-kwargs", env, "--backend", "ray", "--ray-address", cluster,
                   "--out", str(tmp_path / "ray"))
    killed = None
    deadline = time.monotonic() + 120
    while killed is None and time.monotonic() < deadline and run.poll() is None:
        workers = _ray_workers()
        if workers:
            killed = workers[0]
            subprocess.run(["kill", "-9", str(killed)])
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
