"""Smoke runs of the benchmarks: they run and print their ratio tables (no timing assertion)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.mark.parametrize(("script", "args", "ratio"), [("bench_step.py", ["--seconds", "0.05"], "/ raw"),
                                                       ("bench_controllers.py", ["--steps", "200"], "closed loop / raw"),
                                                       ("bench_vector.py", ["--ticks", "40", "--sizes", "1", "2"],
                                                        "closed loop per arm / raw")])
def test_benchmark_runs(script, args, ratio):
    done = subprocess.run([sys.executable, str(BENCHMARKS / script), *args], capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "ElasticArm-v0" in done.stdout and "FrictionArm-v0" in done.stdout
    assert ratio in done.stdout
