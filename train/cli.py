"""lc-train: train Stable-Baselines3 residual policies on top of the analytic controllers.

examples:
  lc-train --env lc_envs/FrictionArmResidual-v0 --algo sac --timesteps 100000 --seed 0 --out runs/res
  lc-train --env lc_envs/FrictionArm-v0 --base rigid-lc --env-kwargs '{"mode": "nullspace"}' ...
  lc-train --env lc_envs/FrictionArm-v0 --base none ...        # from scratch, same features
  lc-train ... --out runs/res --timesteps 200000 --resume      # extend a run

--env takes a plant (lc_envs/ElasticArm-v0, lc_envs/FrictionArm-v0) or its residual id;
--base names the base controller (default: the plant's analytic controller; none: the agent
commands the torques itself). --env-kwargs holds plant keywords and the residual wrapper's
(scale, mode, action_repeat, base_kwargs, base_state). --hyperparams is a JSON or YAML file
of SB3 constructor arguments, plus normalize, eval_freq and eval_episodes. The run directory
holds config.json, model.zip, best_model.zip, evaluations.jsonl and tb/; evaluate it with
lc-eval --policy DIR.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

__all__ = ["main"]


def _parser() -> argparse.ArgumentParser:
    description, epilog = __doc__.split("\n\n", 1)
    p = argparse.ArgumentParser(prog="lc-train", description=description.split(": ", 1)[1],
                                formatter_class=argparse.RawDescriptionHelpFormatter, epilog=epilog)
    p.add_argument("--env", required=True, help="plant or residual environment id")
    p.add_argument("--base", default=None, help="base controller name, or 'none' (default: the plant's)")
    p.add_argument("--algo", choices=("sac", "td3", "ppo"), default="sac", help="SB3 algorithm (default: sac)")
    p.add_argument("--timesteps", type=int, required=True, help="total environment steps of training")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the algorithm and the training environments, >= 0 (default: 0)")
    p.add_argument("--out", type=Path, required=True, help="run directory")
    p.add_argument("--env-kwargs", default="{}", help="JSON object of plant and wrapper keywords")
    p.add_argument("--hyperparams", type=Path, default=None, help="JSON or YAML file of hyperparameters")
    p.add_argument("--condition", default=None,
                   help="train under an imperfection condition (lc-eval --list shows them; default: nominal)")
    p.add_argument("--n-envs", type=int, default=1, help="parallel training environments (default: 1)")
    p.add_argument("--resume", action="store_true", help="extend the run in --out to --timesteps")
    p.add_argument("--gym-packages", nargs="+", default=[], metavar="MODULE",
                   help="modules to import first: packages that declare plants of their own (docs/extending.md)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def _hyperparams(path: Path | None) -> dict:
    if path is None:
        return {}
    text = path.read_text()
    if path.suffix in (".yaml", ".yml"):
        import yaml

        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError as err:
            raise ValueError(f"--hyperparams {path} is not valid YAML: {err}") from None
    else:
        try:
            value = json.loads(text)
        except json.JSONDecodeError as err:
            raise ValueError(f"--hyperparams {path} is not valid JSON: {err}") from None
    if not isinstance(value, dict):
        raise ValueError(f"--hyperparams {path} must hold a mapping of hyperparameters")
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
    if args.base is not None:
        env_kwargs["base"] = args.base
    try:
        from lc_envs.registration import import_packages

        import_packages(args.gym_packages)
        if args.condition is not None:
            from baselines.conditions import get_condition

            condition = get_condition(args.condition)
            condition.check_plant(args.env)
            env_kwargs = condition.residual_env_kwargs(env_kwargs)
        from train.config import TrainConfig
        from train.run import train

        config = TrainConfig(args.env, args.timesteps, args.algo, args.seed, env_kwargs, _hyperparams(args.hyperparams),
                             args.n_envs, tuple(args.gym_packages))
        model = train(config, args.out, args.resume, show_progress=not args.quiet)
    except ModuleNotFoundError as err:  # the CLI's optional dependencies
        print(f"lc-train: error: {err.name} is not installed; pip install 'lc-envs[rl]'", file=sys.stderr)
        return 2
    except (ValueError, TypeError, OSError) as err:
        print(f"lc-train: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        if (args.out / "model.zip").exists():
            print(f"\nlc-train: interrupted; the model so far is saved in {args.out} (extend it with --resume)",
                  file=sys.stderr)
        else:
            print(f"\nlc-train: interrupted before training started; nothing to extend in {args.out}",
                  file=sys.stderr)
        return 130
    print(f"model: {model}\nconfig: {args.out / 'config.json'}\nevaluate: lc-eval --policy {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
