"""Retrain the shipped policies of ``eval/policies/`` from their seeds.

    python benchmarks/train_designs.py [--only NAME ...] [--parallel 2] [--out policies]

Each policy of :data:`eval.designs.POLICIES` is an ``lc-train`` run with the keywords,
hyperparameters, timesteps and seed stated there; ``--parallel N`` runs N trainings at once
(one core each). The run directories replace those in ``--out``; what training writes only
to resume (the replay buffer) and TensorBoard logs are removed, so that what remains is what
``lc-eval`` needs: ``config.json``, ``model.zip`` and ``vecnormalize.npz`` (the run's best
periodic evaluation, on seeds never used by the scenarios: its ``best_model.zip`` and the
normalization statistics saved with it) and the learning curve ``evaluations.jsonl``. The
wall time of each training goes to ``OUT/<name>/training.json``, the learning curves of all
of them to ``OUT/learning_curves.png``.
Then ``lc-eval --scenario designs-elastic`` and ``--scenario designs-friction`` evaluate them
(``designs-elastic-model`` and ``designs-robots`` run no learned design).
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from eval.designs import POLICIES, POLICY_DIR, PolicySpec  # noqa: E402
from eval.plots import plot_learning_curves  # noqa: E402

#: files of a run directory that evaluation needs, and their names in the shipped directory
KEEP = {"config.json": "config.json", "best_model.zip": "model.zip", "best_vecnormalize.npz": "vecnormalize.npz",
        "evaluations.jsonl": "evaluations.jsonl", "training.json": "training.json"}


def _command(spec: PolicySpec, out: Path, hyperparams: Path) -> list[str]:
    condition = [] if spec.condition is None else ["--condition", spec.condition]
    env_kwargs = {**spec.env_kwargs, **spec.training_plant}
    return [sys.executable, "-m", "train.cli", "--env", spec.env_id, "--algo", spec.algo,
            "--timesteps", str(spec.timesteps), "--seed", str(spec.seed), "--out", str(out),
            "--env-kwargs", json.dumps(env_kwargs), "--hyperparams", str(hyperparams), "--quiet", *condition]


def _finish(name: str, run: Path, out: Path, seconds: float) -> None:
    (run / "training.json").write_text(json.dumps({"policy": name, "wall_seconds": round(seconds, 1)}, indent=2))
    target = out / name
    if target.exists():
        shutil.rmtree(target)
    target.mkdir(parents=True)
    for file, shipped in KEEP.items():
        if (run / file).exists():
            shutil.copy2(run / file, target / shipped)
    print(f"{name}: {seconds / 60:.1f} min -> {target}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="+", choices=sorted(POLICIES), help="retrain only these policies")
    parser.add_argument("--parallel", type=int, default=2, help="trainings at once (default: 2)")
    parser.add_argument("--out", type=Path, default=POLICY_DIR, help=f"where the policies go (default: {POLICY_DIR})")
    args = parser.parse_args()
    names = args.only or list(POLICIES)
    with tempfile.TemporaryDirectory(prefix="train-designs-") as tmp:
        pending = list(names)
        running: dict[str, tuple[subprocess.Popen, float]] = {}
        while pending or running:
            while pending and len(running) < max(1, args.parallel):
                name = pending.pop(0)
                spec = POLICIES[name]
                hyperparams = Path(tmp) / f"{name}.json"
                hyperparams.write_text(json.dumps(spec.hyperparams))
                running[name] = (subprocess.Popen(_command(spec, Path(tmp) / name, hyperparams)), time.perf_counter())
            time.sleep(1.0)
            for name, (proc, start) in list(running.items()):
                if proc.poll() is None:
                    continue
                del running[name]
                if proc.returncode != 0:
                    sys.exit(f"training {name} failed (exit status {proc.returncode}): {' '.join(proc.args)}")
                _finish(name, Path(tmp) / name, args.out, time.perf_counter() - start)
    curves = {name: [json.loads(line) for line in (args.out / name / "evaluations.jsonl").read_text().splitlines()]
              for name in POLICIES if (args.out / name / "evaluations.jsonl").exists()}
    print(f"learning curves: {plot_learning_curves(curves, args.out / 'learning_curves.png')}")


if __name__ == "__main__":
    main()
