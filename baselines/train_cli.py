"""``lc-train``: train Stable-Baselines3 residual policies on top of the analytic controllers.

    lc-train --env lc_envs/FrictionArmResidual-v0 --algo sac --timesteps 100000 --seed 0 --out runs/res
    lc-train --env lc_envs/FrictionArm-v0 --base rigid-lc --env-kwargs '{"mode": "nullspace"}' ...
    lc-train --env lc_envs/FrictionArm-v0 --base none ...        # from scratch, same features
    lc-train ... --out runs/res --timesteps 200000 --resume      # continue a run

``--env`` takes a plant (``lc_envs/ElasticArm-v0``, ``lc_envs/FrictionArm-v0``) or its residual
id; ``--base`` names the base controller (default: the plant's analytic controller;
``none``: the agent commands the torques itself). ``--env-kwargs`` holds plant keywords and
the residual wrapper's (``scale``, ``mode``, ``action_repeat``, ``base_kwargs``,
``base_state``; see :mod:`lc_envs.wrappers`). ``--hyperparams`` is a JSON or YAML file of
SB3 constructor arguments (plus ``normalize``, ``eval_freq``, ``eval_episodes``). The run
directory is described in :mod:`baselines.train`; evaluate it with ``lc-eval --policy DIR``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

__all__ = ["main"]


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="lc-train", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__.split("\n\n", 1)[1])
    p.add_argument("--env", required=True, help="plant or residual environment id")
    p.add_argument("--base", default=None, help="base controller name, or 'none' (default: the plant's)")
    p.add_argument("--algo", choices=("sac", "td3", "ppo"), default="sac", help="SB3 algorithm (default sac)")
    p.add_argument("--timesteps", type=int, required=True, help="total environment steps of training")
    p.add_argument("--seed", type=int, default=0, help="seed of the algorithm and the training environments")
    p.add_argument("--out", type=Path, required=True, help="run directory")
    p.add_argument("--env-kwargs", default="{}", help="JSON object of plant and wrapper keywords")
    p.add_argument("--hyperparams", type=Path, default=None, help="JSON or YAML file of hyperparameters")
    p.add_argument("--n-envs", type=int, default=1, help="parallel training environments (subprocesses)")
    p.add_argument("--resume", action="store_true", help="continue the run in --out up to --timesteps")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def _hyperparams(path: Path | None) -> dict:
    if path is None:
        return {}
    text = path.read_text()
    if path.suffix in (".yaml", ".yml"):
        import yaml

        value = yaml.safe_load(text)
    else:
        value = json.loads(text)
    if not isinstance(value, dict):
        raise ValueError(f"{path} must hold a mapping of hyperparameters")
    return value


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        env_kwargs = json.loads(args.env_kwargs)
    except json.JSONDecodeError as err:
        parser.error(f"--env-kwargs is not valid JSON: {err}")
    if not isinstance(env_kwargs, dict):
        parser.error("--env-kwargs must be a JSON object")
    try:
        from baselines.train import train

        model = train(args.env, args.base, args.algo, args.timesteps, args.seed, args.out, env_kwargs,
                      _hyperparams(args.hyperparams), args.n_envs, args.resume, show_progress=not args.quiet)
    except (ValueError, TypeError, OSError) as err:
        print(f"lc-train: error: {err}", file=sys.stderr)
        return 2
    print(f"model: {model}\nconfig: {args.out / 'config.json'}\nevaluate: lc-eval --policy {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
