"""docs/extending.md's plant of one's own is true: the package built from its blocks (the
MJCF and the module) runs through the CLIs with --gym-packages, in workers too."""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = (ROOT / "docs" / "extending.md").read_text()


def _block(language: str, containing: str) -> str:
    return next(b for b in re.findall(rf"```{language}\n(.*?)```", DOC, flags=re.S) if containing in b)


def _package(tmp_path: Path, monkeypatch) -> None:
    package = tmp_path / "my_lab"
    package.mkdir()
    (package / "two_link.xml").write_text(_block("xml", '<mujoco model="two_link">'))
    (package / "__init__.py").write_text(_block("python", 'id="my_lab/TwoLinkArm-v0"'))
    # importable here and in the workers the CLIs spawn
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(tmp_path), str(ROOT), os.environ.get("PYTHONPATH", "")]))


def test_a_plant_of_ones_own_package_runs_through_the_clis(tmp_path, monkeypatch, capsys):
    from eval.cli import main as lc_eval
    from train.cli import main as lc_train

    _package(tmp_path, monkeypatch)
    commands = [line.split() for line in _block("bash", "--gym-packages my_lab").strip().splitlines()]
    assert [c[:3] for c in commands] == [["lc-eval", "--gym-packages", "my_lab"], ["lc-train", "--gym-packages", "my_lab"],
                                         ["lc-eval", "--gym-packages", "my_lab"]]
    without = lc_eval([*commands[0][3:], "--out", str(tmp_path / "no")])  # before the package is imported
    assert without == 2 and "--gym-packages" in capsys.readouterr().err
    missing = lc_eval(["--gym-packages", "no_such_lab", *commands[0][3:], "--out", str(tmp_path / "no")])
    assert missing == 2 and "cannot import 'no_such_lab'" in capsys.readouterr().err
    short = ["--episodes", "2", "--env-kwargs", json.dumps({"episode_seconds": 1.0}), "--no-plots", "--no-floquet",
             "--quiet", "--out", str(tmp_path / "eval")]
    assert lc_eval([*commands[0][1:], *short]) == 0, capsys.readouterr().err  # its two workers import it too
    records = [json.loads(line) for line in (tmp_path / "eval" / "episodes.jsonl").read_text().splitlines()]
    assert len(records) == 2 and all(r["env"] == "my_lab/TwoLinkArm-v0" for r in records)
    run = tmp_path / "train"
    hyperparams = tmp_path / "hp.json"
    hyperparams.write_text(json.dumps({"learning_starts": 20, "batch_size": 8, "eval_freq": 40, "eval_episodes": 1}))
    train = [a if a != "runs/two-link" else str(run) for a in commands[1][1:]]
    train[train.index("--timesteps") + 1] = "40"
    assert lc_train([*train, "--algo", "td3", "--hyperparams", str(hyperparams), "--env-kwargs",
                     json.dumps({"episode_seconds": 0.2}), "--quiet"]) == 0, capsys.readouterr().err
    policy = [a if a != "runs/two-link" else str(run) for a in commands[2][1:]]
    assert lc_eval([*policy, "--episodes", "1", "--no-plots", "--no-floquet", "--quiet", "--out",
                    str(tmp_path / "policy")]) == 0, \
        capsys.readouterr().err
