"""lc-eval: simulate limit-cycle controllers and compare them on energy and orbit metrics.

examples:
  lc-eval                                   # the quick default scenario
  lc-eval --list                            # scenarios and controllers
  lc-eval --scenario friction-paper --out runs/friction-paper
  lc-eval --env lc_envs/FrictionArm-v0 --controller rigid-lc --controller friction-lc \\
          --env-kwargs '{"H_d": 0.3}' --episodes 4 --seed 0 --out runs/mine --workers 2
  lc-eval --scenario sweep-mass --out runs/sweep --resume    # complete an interrupted run
  lc-eval --summarize runs/sweep                             # rebuild summary and report

With --env, every --controller is one case (named after it) and the episodes start from
seeded random states near the submanifold (initial_state "random") unless --env-kwargs
says otherwise; episode k uses seed S + k. Results are written to the output directory as
they come (episodes.jsonl), the summary table is printed. --workers N runs episodes in N
local processes (the same numbers as one), --backend ray on a Ray cluster (--ray-address;
a local instance without it).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import gymnasium as gym

from baselines import CONTROLLERS, controller_names
from baselines.conditions import CONDITIONS, get_condition
from baselines.registry import ADAPTATION_SUFFIX
from eval.scenarios import SCENARIOS, Case, Scenario, get_scenario
from lc_envs.registration import PLANTS, plant_id

__all__ = ["main"]


def _parser() -> argparse.ArgumentParser:
    description, epilog = __doc__.split("\n\n", 1)
    p = argparse.ArgumentParser(prog="lc-eval", description=description.split(": ", 1)[1],
                                formatter_class=argparse.RawDescriptionHelpFormatter, epilog=epilog)
    what = p.add_mutually_exclusive_group()
    what.add_argument("--scenario", help="run a named scenario (see --list); default: 'default'")
    what.add_argument("--env", help="environment id for an ad-hoc run, e.g. lc_envs/FrictionArm-v0")
    what.add_argument("--list", action="store_true", help="list scenarios and controllers, then exit")
    what.add_argument("--summarize", type=Path, metavar="DIR",
                      help="rebuild summary.json/summary.md/report.md (and plots) of DIR from its episodes.jsonl")
    p.add_argument("--controller", action="append", default=[], help="controller name (repeatable; with --env)")
    p.add_argument("--policy", action="append", default=[], type=Path, metavar="DIR",
                   help="an lc-train run directory (repeatable): evaluate its policy beside the controllers")
    p.add_argument("--env-kwargs", default="{}", help="JSON object of keywords for gym.make (with --env)")
    p.add_argument("--controller-kwargs", default="{}", help="JSON object of controller options (with --env)")
    p.add_argument("--condition", default=None,
                   help="imperfection condition of every case (with --env or --policy; see --list)")
    p.add_argument("--episodes", type=_positive, default=None, help="episodes per case (seeds S, S+1, ...)")
    p.add_argument("--seed", type=_nonnegative, default=None,
                   help="first seed, >= 0 (default: the scenario's, 0 for most)")
    p.add_argument("--out", type=Path, default=None, help="output directory (default runs/<scenario>)")
    p.add_argument("--workers", type=_positive, default=1, help="parallel episodes (local processes or Ray tasks)")
    p.add_argument("--backend", choices=("process", "ray"), default="process", help="where parallel episodes run")
    p.add_argument("--ray-address", default=None, help="address of a running Ray cluster (--backend ray)")
    p.add_argument("--no-floquet", action="store_true",
                   help="skip the Floquet multipliers and the contraction rate (both null)")
    p.add_argument("--resume", action="store_true", help="keep the episodes already in DIR and run the rest")
    p.add_argument("--save-trajectories", action="store_true", help="write each episode's time series as .npz")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("--gym-packages", nargs="+", default=[], metavar="MODULE",
                   help="modules to import first (every worker too): packages that declare plants of their own "
                        "(docs/extending.md)")
    p.add_argument("--video", action="store_true",
                   help="also write a real-time mp4 of each case's first seed to OUT/videos (needs MoviePy)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def _integer(low: int, what: str):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer {what}, got {text!r}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"must be an integer {what}, got {value}")
        return value

    return parse


_positive, _nonnegative = _integer(1, ">= 1"), _integer(0, ">= 0")


def _json_arg(parser: argparse.ArgumentParser, text: str, name: str) -> dict:
    try:
        value = json.loads(text)
    except json.JSONDecodeError as err:
        parser.error(f"{name} is not valid JSON: {err}")
    if not isinstance(value, dict):
        parser.error(f"{name} must be a JSON object, got {text!r}")
    return value


def _list() -> str:
    lines = ["Scenarios:"]
    for s in SCENARIOS.values():
        lines.append(f"  {s.name:<24} {s.description}")
        lines += [f"      case {c.name:<26} {c.controller:<12} {c.env_id}" for c in s.cases[:12]]
        if len(s.cases) > 12:
            lines.append(f"      ... {len(s.cases) - 12} more cases")
    lines.append("Conditions (--condition):")
    for c in CONDITIONS.values():
        plants = [pid for pid, plant in PLANTS.items() if c.name in plant.conditions]
        lines.append(f"  {c.name:<24} {c.description}  [{', '.join(plants)}]")
    lines.append("Controllers:")
    for name in sorted(CONTROLLERS):
        envs = [eid for eid in PLANTS if name in controller_names(eid)]
        lines.append(f"  {name:<24} {CONTROLLERS[name].__doc__.strip().splitlines()[0]}  [{', '.join(envs)}]")
    lines.append(f"  {'<name>' + ADAPTATION_SUFFIX:<24} the controller with its model adapted online from the measured energy "
                 "balance (baselines.adaptation)")
    return "\n".join(lines)


def _adhoc_scenario(args, parser) -> Scenario:
    if args.env and not args.controller:
        parser.error("--env needs at least one --controller")
    if args.env:
        plant_id(args.env)  # an lc_envs id, or ValueError naming the accepted ones
    elif args.controller:  # beside a policy: on its plant, with the plant keywords it was trained with
        from baselines.learned import read_config
        from baselines.residual import RESIDUAL_KEYS

        config = read_config(args.policy[0])
        args.env = plant_id(config["env_id"])
        trained = {k: v for k, v in config["env_kwargs"].items() if k not in RESIDUAL_KEYS}
        args.env_kwargs = json.dumps({**trained, **_json_arg(parser, args.env_kwargs, "--env-kwargs")})
    env_kwargs = _json_arg(parser, args.env_kwargs, "--env-kwargs")
    env_kwargs.setdefault("initial_state", "random")
    ctrl_kwargs = _json_arg(parser, args.controller_kwargs, "--controller-kwargs")
    repeated = sorted({c for c in args.controller if args.controller.count(c) > 1})
    if repeated:
        parser.error(f"--controller {', '.join(repeated)} given more than once (it would run the same seeds twice)")
    condition = None if args.condition is None else get_condition(args.condition)
    if condition is not None:
        for given, fixed, flag in ((env_kwargs, condition.env_kwargs, "--env-kwargs"),
                                   (ctrl_kwargs, condition.controller_kwargs, "--controller-kwargs")):
            clash = sorted(given.keys() & fixed.keys())
            if clash:
                parser.error(f"{flag} sets {', '.join(clash)}, which --condition {condition.name} fixes "
                             f"({', '.join(f'{k}={fixed[k]!r}' for k in clash)}); give one of them")
    if condition is not None and args.env:
        condition.check_plant(args.env)
        env_kwargs, ctrl_kwargs = {**env_kwargs, **condition.env_kwargs}, {**ctrl_kwargs, **condition.controller_kwargs}
    label = None if condition is None else condition.name
    cases = [Case(name, args.env, name, env_kwargs, ctrl_kwargs, condition=label) for name in args.controller]
    references: list[tuple[str, str]] = []
    for directory in args.policy:
        from baselines.learned import read_config

        config = read_config(directory)  # checks the directory: config.json with its keys, model.zip
        plant = plant_id(config["env_id"])
        if args.env and plant_id(args.env) != plant:
            parser.error(f"--policy {directory} was trained on {plant}, not on --env {args.env}")
        policy_kwargs = {**config["env_kwargs"], **env_kwargs}
        if condition is not None:
            condition.check_plant(plant)
            policy_kwargs = condition.residual_env_kwargs(policy_kwargs)
        names = {c.name for c in cases}
        name = directory.name if directory.name not in names else f"{directory.name}-{len(cases)}"
        cases.append(Case(name, config["env_id"], f"{config['algo']}+{config['base']}", policy_kwargs,
                          policy_dir=str(directory), condition=label))
        comparison = _comparison_cases(name, config, policy_kwargs, label)
        cases += comparison
        references += [(c.name, comparison[0].name) for c in (cases[-len(comparison) - 1], *comparison[1:])]
    what = [args.env] if args.env else []
    return Scenario(name="adhoc", description=", ".join(what + [c.name for c in cases]), cases=tuple(cases),
                    references=tuple(references))


def _comparison_cases(name: str, config: dict, policy_kwargs: dict, condition: str | None) -> list[Case]:
    """What a residual policy is judged against, in its own residual environment on the same
    starts: its base alone (the zero residual), the base with its model adapted where the base
    does not adapt already, and the hand-written rule of its mode (baselines.rules); the base
    first. None for a policy learned without a base."""
    from baselines.registry import ADAPTATION_SUFFIX
    from baselines.rules import RULES

    base = config["base"]
    if base in (None, "none"):
        return []
    cases = [Case(f"{name}:base", config["env_id"], "zero-residual", policy_kwargs, condition=condition)]
    if not base.endswith(ADAPTATION_SUFFIX):
        cases.append(Case(f"{name}:base{ADAPTATION_SUFFIX}", config["env_id"], "zero-residual",
                          {**policy_kwargs, "base": base + ADAPTATION_SUFFIX}, condition=condition))
    mode = policy_kwargs.get("mode", "torque")
    cases += [Case(f"{name}:{rule}", config["env_id"], rule, policy_kwargs, condition=condition)
              for rule, cls in RULES.items() if mode in cls.modes]
    return cases


def _start_run(out_dir: Path, scenario: Scenario, seeds: list[int], argv, resume: bool) -> None:
    """Write ``run.json``, or with ``resume`` check that the directory holds this run."""
    from eval.records import check_resume, read_episodes, run_identity
    from eval.report import write_run_info

    if resume and (out_dir / "run.json").exists():
        check_resume(out_dir, run_identity(scenario, seeds))
    elif resume and read_episodes(out_dir / "episodes.jsonl"):
        raise ValueError(f"--resume: {out_dir} holds episodes but no run.json to say which run they belong to; "
                         "choose another --out")
    else:
        write_run_info(out_dir, scenario, seeds, argv)


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    if args.list:
        print(_list())
        return 0
    if args.env is None and args.controller and not args.policy:
        parser.error("--controller needs --env (or a --policy, on whose plant it then runs)")
    if args.workers < 1:
        parser.error("--workers must be >= 1")
    if args.ray_address is not None and args.backend != "ray":
        parser.error("--ray-address names a Ray cluster for --backend ray; add --backend ray (or drop --ray-address)")
    try:
        from lc_envs.registration import import_packages

        import_packages(args.gym_packages)
        # heavy imports after argument parsing, so that --help and --list stay fast
        from eval.records import RunLock
        from eval.report import finish_run, summarize_dir
        from eval.runner import RunOptions, check_cases, run_cases

        if args.summarize is not None:
            print(summarize_dir(args.summarize, plots=not args.no_plots))
            return 0
        adhoc = args.env or args.policy
        if adhoc and args.scenario:
            parser.error("--policy and --env make their own cases; they do not combine with --scenario")
        if not adhoc and (args.env_kwargs != "{}" or args.controller_kwargs != "{}" or args.condition):
            parser.error("--env-kwargs, --controller-kwargs and --condition apply to --env and --policy runs; "
                         "a scenario's cases fix their own keywords (lc-eval --list)")
        scenario = _adhoc_scenario(args, parser) if adhoc else get_scenario(args.scenario or "default")
        if adhoc:
            check_cases(scenario.cases)  # bad keywords fail here, before anything is written
        episodes = args.episodes if args.episodes is not None else scenario.episodes
        out_dir = args.out or Path("runs") / scenario.name
        first = scenario.first_seed if args.seed is None else args.seed
        seeds = list(range(first, first + episodes))
        options = RunOptions(workers=args.workers, backend=args.backend, ray_address=args.ray_address,
                             floquet=not args.no_floquet and scenario.floquet,
                             save_trajectories=args.save_trajectories,
                             show_progress=not args.quiet, gym_packages=tuple(args.gym_packages))
        with RunLock(out_dir):
            _start_run(out_dir, scenario, seeds, argv, args.resume)
            results = run_cases(scenario.cases, seeds, out_dir, options, resume=args.resume)
            text = finish_run(scenario, results, out_dir, plots=not args.no_plots)
        if args.video:
            from eval.video import record_video

            for case in scenario.cases:
                print(f"video: {record_video(case, seeds[0], out_dir / 'videos')}", file=sys.stderr)
    except ModuleNotFoundError as err:  # the CLI's optional dependencies
        extra = "rl" if err.name in ("stable_baselines3", "torch") else "eval"
        print(f"lc-eval: error: {err.name} is not installed; pip install 'lc-envs[{extra}]'", file=sys.stderr)
        return 2
    except (ValueError, TypeError, gym.error.Error) as err:
        print(f"lc-eval: error: {err}", file=sys.stderr)
        return 2
    except OSError as err:
        print(f"lc-eval: error: cannot write the results: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("\nlc-eval: interrupted; finished episodes are in episodes.jsonl (complete them with --resume)",
              file=sys.stderr)
        return 130
    print(text)
    print(f"\nresults in {out_dir}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
