"""Reference experiment: where residual learning helps.

    python benchmarks/residual_mismatch.py [--timesteps 50000] [--out runs/residual-mismatch] [--parallel]

The base controller is imperfect for a stated reason: ``rigid-lc`` on the FrictionArm with
the plant's default friction, which it does not compensate (Paper F Fig. 6: the oscillation
dies). Three designs are trained or taken as they are, at the same number of environment
steps, and evaluated on 5 seeds never used in training (20000 ... 20004):

- base alone: ``rigid-lc``;
- base + residual: SAC on ``FrictionArmResidual-v0`` with base ``rigid-lc``, a 1-D residual
  along the nullspace direction (it cannot fight the constraint controller), ±2 N m;
- RL from scratch: SAC commanding all six torques (±30 N m: twice the largest static gravity
  torque, ~16 N m at the shoulder) with the same observation (plant state, H_d and the task
  features);
- for reference, the analytic friction compensation ``friction-lc``.

All agents act every 10 control ticks (100 Hz; the base runs at 1 kHz). Episodes: 10 s
from seeded random starts near the submanifold, H_d = 0.2 J. Training runs take a seed each
(0); the evaluation reuses lc-eval, so the table has the usual metrics with bootstrap CIs.
Writes OUT/residual, OUT/scratch (lc-train runs), OUT/eval (lc-eval run) and
OUT/learning_curves.png, and prints the results table.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

PLANT = "lc_envs/FrictionArm-v0"
PLANT_KWARGS = {"H_d": 0.2, "episode_seconds": 10.0, "initial_state": "random"}
AGENT = {"action_repeat": 10}
EVAL_SEED = 20000
HYPERPARAMS = {"eval_freq": 5_000, "eval_episodes": 3}


def _train(out: Path, base: str, extra: dict, timesteps: int, hyperparams: Path) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "train.cli", "--env", PLANT, "--base", base, "--algo", "sac",
           "--timesteps", str(timesteps), "--seed", "0", "--out", str(out), "--hyperparams", str(hyperparams),
           "--env-kwargs", json.dumps({**PLANT_KWARGS, **AGENT, **extra}), "--quiet"]
    return subprocess.Popen(cmd)


def _learning_curves(runs: dict[str, Path], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for label, run in runs.items():
        rows = [json.loads(line) for line in (run / "evaluations.jsonl").read_text().splitlines()]
        steps = [r["timesteps"] for r in rows]
        axes[0].plot(steps, [r["energy_rmse"] for r in rows], "o-", label=label)
        axes[1].plot(steps, [r["orbit_error"] for r in rows], "o-", label=label)
    for ax, name in zip(axes, ("energy_rmse [J]", "orbit_error [rad]"), strict=True):
        ax.set_xlabel("environment steps (agent, 100 Hz)")
        ax.set_ylabel(name)
        ax.set_yscale("log")
        ax.grid(True, alpha=0.3)
        ax.legend()
    fig.suptitle("evaluation during training (3 episodes, seeds 10000-10002)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timesteps", type=int, default=50_000)
    parser.add_argument("--out", type=Path, default=Path("runs/residual-mismatch"))
    parser.add_argument("--parallel", action="store_true", help="train both agents at once (one core each)")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    hyperparams = args.out / "hyperparams.json"
    hyperparams.write_text(json.dumps(HYPERPARAMS))
    runs = {"base + residual": args.out / "residual", "RL from scratch": args.out / "scratch"}
    start = time.perf_counter()
    jobs = [(runs["base + residual"], "rigid-lc", {"mode": "nullspace", "scale": 2.0}),
            (runs["RL from scratch"], "none", {"scale": 30.0})]
    procs = []
    for out, base, extra in jobs:
        procs.append(_train(out, base, extra, args.timesteps, hyperparams))
        if not args.parallel:
            procs[-1].wait()
    for p in procs:
        if p.wait() != 0:
            sys.exit(f"training failed: {p.args}")
    print(f"training: {time.perf_counter() - start:.0f} s")
    _learning_curves(runs, args.out / "learning_curves.png")
    cmd = [sys.executable, "-m", "eval.cli", "--env", PLANT, "--controller", "rigid-lc", "--controller", "friction-lc",
           "--policy", str(runs["base + residual"]), "--policy", str(runs["RL from scratch"]),
           "--env-kwargs", json.dumps(PLANT_KWARGS), "--episodes", "5", "--seed", str(EVAL_SEED), "--no-floquet",
           "--out", str(args.out / "eval"), "--quiet"]
    subprocess.run(cmd, check=True)
    summary = json.loads((args.out / "eval" / "summary.json").read_text())["cases"]
    print("| design | energy_rmse [J] | H_final_mean [J] | orbit_error [rad] | torque_sq_integral [N² m² s] |")
    print("|---|---|---|---|---|")
    for name, s in summary.items():
        cells = []
        for metric in ("energy_rmse", "H_final_mean", "orbit_error", "torque_sq_integral"):
            m = s["metrics"][metric]
            cells.append("–" if m["mean"] is None else f"{m['mean']:.4g} [{m['ci_low']:.3g}, {m['ci_high']:.3g}]")
        print(f"| {name} ({s['controller']}) | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
