"""docs/extending.md's plant of one's own is true: the package built from its blocks (the
MJCF and the module) runs through the CLIs with --gym-packages, in workers too."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = (ROOT / "docs" / "extending.md").read_text()


def _block(language: str, containing: str) -> str:
    return next(b for b in re.findall(rf"```{language}\n(.*?)```", DOC, flags=re.S) if containing in b)


def _package(tmp_path: Path) -> dict[str, str]:
    package = tmp_path / "my_lab"
    package.mkdir()
    (package / "two_link.xml").write_text(_block("xml", '<mujoco model="two_link">'))
    (package / "__init__.py").write_text(_block("python", 'id="my_lab/TwoLinkArm-v0"'))
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), str(ROOT)])}


def _run(program: str, *args: str, env: dict[str, str]) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", program, *args], capture_output=True, text=True, env=env,
                          timeout=600)


def test_a_plant_of_ones_own_package_runs_through_the_clis(tmp_path):
    env = _package(tmp_path)
    commands = [line.split() for line in _block("bash", "--gym-packages my_lab").strip().splitlines()]
    assert [c[:3] for c in commands] == [["lc-eval", "--gym-packages", "my_lab"], ["lc-train", "--gym-packages", "my_lab"],
                                         ["lc-eval", "--gym-packages", "my_lab"]]
    short = ["--episodes", "2", "--env-kwargs", json.dumps({"episode_seconds": 1.0}), "--no-plots", "--no-floquet",
             "--quiet", "--out", str(tmp_path / "eval")]
    done = _run("eval.cli", *commands[0][1:], *short, env=env)
    assert done.returncode == 0, done.stderr
    records = [json.loads(line) for line in (tmp_path / "eval" / "episodes.jsonl").read_text().splitlines()]
    assert len(records) == 2 and all(r["env"] == "my_lab/TwoLinkArm-v0" for r in records)
    run = tmp_path / "train"
    hyperparams = tmp_path / "hp.json"
    hyperparams.write_text(json.dumps({"learning_starts": 20, "batch_size": 8, "eval_freq": 40, "eval_episodes": 1}))
    train = [a if a != "runs/two-link" else str(run) for a in commands[1][1:]]
    train[train.index("--timesteps") + 1] = "40"
    done = _run("train.cli", *train, "--algo", "td3", "--hyperparams", str(hyperparams), "--env-kwargs",
                json.dumps({"episode_seconds": 0.2}), "--quiet", env=env)
    assert done.returncode == 0, done.stderr
    done = _run("eval.cli", *[a if a != "runs/two-link" else str(run) for a in commands[2][1:]], "--episodes", "1",
                "--no-plots", "--quiet", "--out", str(tmp_path / "policy"), env=env)
    assert done.returncode == 0, done.stderr
    without = _run("eval.cli", *commands[0][3:], "--out", str(tmp_path / "no"), env=env)
    assert without.returncode == 2 and "--gym-packages" in without.stderr
    missing = _run("eval.cli", "--gym-packages", "no_such_lab", *commands[0][3:], "--out", str(tmp_path / "no"),
                   env=env)
    assert missing.returncode == 2 and "cannot import 'no_such_lab'" in missing.stderr
