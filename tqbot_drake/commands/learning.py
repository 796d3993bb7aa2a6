"""`tqbot train`, `evaluate`, `export-policy`: the learning commands (they need the ``[rl]``
extras: `tqbot` says so when they are missing). The learning studies are in
`tqbot_drake.commands.learning_studies`."""

from pathlib import Path

import yaml

from tqbot_drake.commands.common import (
    aligned,
    engine_option,
    positive_float,
    positive_int,
    scenario,
    scenario_path,
)
from tqbot_drake.errors import UserError


def run_config(args):
    """(config, config_path, seed) of ``--config``: a run's resolved config.yaml repeats that
    run (its configuration and seed); any other YAML layers over the defaults."""
    config, config_path, seed = None, args.config, args.seed
    if args.config:
        path = Path(args.config)
        if not path.is_file():
            raise UserError(f"--config {args.config!r}: no such file")
        run = yaml.safe_load(path.read_text())
        if isinstance(run, dict) and {"task", "seed", "config"} <= set(run):
            if run["task"] != args.task:
                raise UserError(f"--config {args.config} is a {run['task']} run, not "
                                f"{args.task}")
            config, config_path = run["config"], None
            seed = run["seed"] if args.seed is None else args.seed
    return config, config_path, 0 if seed is None else seed


def engine_scenario_text(args) -> str | None:
    """`scenario_text` with ``--engine`` (where given) as its ``physics.engine``: the YAML the
    run's workers build their scenario from."""
    text = scenario_text(args)
    if not getattr(args, "engine", None):
        return text
    tree = (yaml.safe_load(text) if text else None) or {}
    if not isinstance(tree, dict):
        raise UserError(f"--scenario {args.scenario!r} must hold a mapping")
    physics = tree.setdefault("physics", {})
    if not isinstance(physics, dict):
        raise UserError(f"--scenario {args.scenario!r}: physics must be a mapping")
    physics["engine"] = args.engine
    return yaml.safe_dump(tree, sort_keys=False)


def scenario_text(args) -> str | None:
    """The --scenario file's YAML (a preset name resolves to its file), for runs that record
    their scenario in their config.yaml."""
    path = scenario_path(args)
    if path is None:
        return None
    if not Path(path).is_file():
        raise UserError(f"--scenario {args.scenario!r}: no such file or preset")
    return Path(path).read_text()


def cmd_train(args) -> dict:
    scenario_yaml = engine_scenario_text(args)
    out = Path(args.out or f"out/train/{args.task}")
    config, config_path, seed = run_config(args)
    common = dict(workers=args.workers, iterations=args.iterations, config=config,
                  config_path=config_path, resume=args.resume, backend=args.backend,
                  address=args.address, seed=seed, scenario_yaml=scenario_yaml,
                  progress=not args.json, max_wall_s=args.max_wall)
    if args.algorithm == "es":
        # Deferred: pydrake (not on the robot's computer).
        from tqbot_drake.rl.es import train_es
        return train_es(args.task, out, init_from=args.init_from, **common)
    # Deferred: rsl_rl (the optional [rl] extras); pydrake (not on the robot's computer).
    from tqbot_drake.rl.training import train
    return train(args.task, out, envs=args.envs, init_from=args.init_from, **common)


def cmd_evaluate(args) -> dict:
    # Deferred: pydrake (not on the robot's computer), and the [rl] extras.
    from tqbot_drake.rl.evaluate import evaluate
    return evaluate(args.policy, args.episodes, args.terrain, args.seed, scenario(args),
                    args.out, args.duration, args.baseline)


def _evaluate_text(result, args) -> str:
    lines = []
    for arm in ("policy", "baseline"):
        a = result[arm]
        label = arm if arm == "policy" else f"baseline ({result['baseline_arm']})"
        lines.append(f"{label}: distance {a['mean_distance_m']:.3f} ± {a['std_distance_m']:.3f}"
                     f" m, forward {a['mean_forward_m']:.3f} m, S "
                     f"{a['mean_stability_value']:.3f}, falls {a['falls']}/{a['episodes']}, "
                     f"reward {a['mean_reward']:.3f}")
    c = result["comparison"]
    for key, what in (("forward_m", "net forward"), ("distance_m", "travel distance")):
        d = c[key]
        lines.append(f"paired {what}, policy − baseline: {d['mean']:+.3f} m "
                     f"[{d['ci95'][0]:+.3f}, {d['ci95'][1]:+.3f}] (95 % bootstrap), ahead in "
                     f"{d['ahead']} of {d['episodes']}")
    lines.append(f"falls: policy {c['falls']}, baseline {c['baseline_falls']}")
    for arm in ("policy", "baseline"):
        t = result[arm].get("tracking")
        if t is not None:
            lines.append(f"speed command, {arm}: RMSE {t['rmse_mps']:.3f} m/s, mean |error| "
                         f"{t['mean_abs_error_mps']:.3f} m/s, slope of achieved against "
                         f"commanded {t['speed_slope']:.2f} ± {t['speed_slope_se']:.2f}")
    if args.out:
        lines.append(f"evaluation.json and plots in {args.out}")
    return "\n".join(lines)


def cmd_export_policy(args) -> dict:
    # Deferred: rsl_rl (the optional [rl] extras); pydrake (not on the robot's computer).
    from tqbot_drake.rl.training import export_checkpoint
    return dict(policy=str(export_checkpoint(args.checkpoint, args.out)))


def register(add) -> None:
    """Adds this module's commands (``add(name, function, help, text=...)`` → subparser)."""
    try:
        # Deferred: pydrake (not on the robot's computer).
        from tqbot_drake.rl.tasks import TASK_NAMES
    except ImportError:  # no pydrake (the robot's computer): only `tqbot bridge` can run
        TASK_NAMES = None
    p = add("train", cmd_train, "train a policy: PPO (rsl-rl-lib, the thesis's) or CMA-ES "
            "over a small linear policy (pycma)", text=lambda r, a: aligned(r, 18))
    p.add_argument("--task", required=True, choices=TASK_NAMES)
    p.add_argument("--algorithm", choices=("ppo", "es"), default="ppo",
                   help="ppo: rsl-rl's PPO on --envs envs; es: CMA-ES, es.population "
                   "candidates a generation (tqbot_drake/rl/es.py)")
    p.add_argument("--envs", type=positive_int, default=8, help="parallel environments (PPO)")
    p.add_argument("--workers", type=positive_int, default=2,
                   help="worker processes (or Ray actors / tasks)")
    p.add_argument("--iterations", type=positive_int, default=100,
                   help="PPO iterations or ES generations to run")
    p.add_argument("--config", help="learning configuration YAML layered over the defaults, "
                   "or a run's config.yaml (policies/NAME/config.yaml) to repeat that run")
    p.add_argument("--out", help="run directory (default out/train/TASK)")
    p.add_argument("--resume", action="store_true", help="continue the run in --out")
    p.add_argument("--init-from", metavar="RUN",
                   help="start a new run from RUN under this --config and --scenario. PPO: "
                   "RUN's actor and critic (a run folder or model_*.pt of the same task; fresh "
                   "optimiser): fine-tuning. ES: RUN's linear map (an ES run folder or "
                   "policy.pt, of any feedback task whose feedback this task can command) "
                   "as generation 0's mean")
    p.add_argument("--backend", choices=("local", "ray"), default="local")
    p.add_argument("--address", help="Ray cluster address (ray backend; default: a local Ray)")
    p.add_argument("--seed", type=int, default=None,
                   help="default 0, or the seed of a run's config.yaml given as --config")
    p.add_argument("--max-wall", type=positive_float, default=None,
                   help="[s] stop after the iteration that passes this wall time")
    engine_option(p)
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p = add("evaluate", cmd_evaluate, "evaluate a trained policy against a baseline arm on "
            "the same episodes (paired differences with 95 %% bootstrap intervals)",
            text=_evaluate_text)
    p.add_argument("--policy", required=True, help="policy.pt or its run folder")
    p.add_argument("--baseline", default="none",
                   help="none (no feedback; a spine task: no spine motion), constant (the "
                   "policy's prior, else the stored constant_offsets), constant:NAME (the "
                   "stored prior NAME) or another policy's path")
    p.add_argument("--episodes", type=positive_int, default=5)
    p.add_argument("--terrain", choices=("flat", "rough"), default=None,
                   help="default: the task's (rough for feedback, flat for spine)")
    p.add_argument("--seed", type=int, default=0, help="evaluation terrain/episode seed")
    p.add_argument("--duration", type=positive_float, default=None,
                   help="[s] per episode (default 20)")
    p.add_argument("--out", help="directory for evaluation.json and the plots")
    engine_option(p)
    p.add_argument("--json", action="store_true")
    p = add("export-policy", cmd_export_policy, "export a PPO checkpoint (model_*.pt or a run "
            "folder) as a deployable policy.pt (TorchScript)", text=lambda r, a: r["policy"])
    p.add_argument("checkpoint", help="model_<it>.pt, or a run folder (its model_latest.pt)")
    p.add_argument("--out", help="the policy file (default policy.pt beside the checkpoint)")
    p.add_argument("--json", action="store_true")


__all__ = ["register", "cmd_train", "cmd_evaluate", "cmd_export_policy", "run_config",
           "scenario_text"]
