"""`tqbot train`, `evaluate`, `experiment`, `export-policy`, `prior-search`, `step-check`:
the learning commands (they need the ``[rl]`` extras: `tqbot` says so when they are missing)."""

from pathlib import Path

import yaml

from tqbot_drake.commands.common import (
    aligned,
    positive_float,
    positive_int,
    scenario,
    scenario_path,
)
from tqbot_drake.errors import UserError


def _run_config(args):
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


def _scenario_text(args) -> str | None:
    """The --scenario file's YAML (a preset name resolves to its file), for runs that record
    their scenario in their config.yaml."""
    path = scenario_path(args)
    if path is None:
        return None
    if not Path(path).is_file():
        raise UserError(f"--scenario {args.scenario!r}: no such file or preset")
    return Path(path).read_text()


def cmd_train(args) -> dict:
    scenario_yaml = _scenario_text(args)
    out = Path(args.out or f"out/train/{args.task}")
    config, config_path, seed = _run_config(args)
    common = dict(workers=args.workers, iterations=args.iterations, config=config,
                  config_path=config_path, resume=args.resume, backend=args.backend,
                  address=args.address, seed=seed, scenario_yaml=scenario_yaml,
                  progress=not args.json, max_wall_s=args.max_wall)
    if args.algorithm == "es":
        # Deferred: pydrake (not on the robot's computer).
        from tqbot_drake.rl.es import train_es
        return train_es(args.task, out, **common)
    # Deferred: rsl_rl (the optional [rl] extras); pydrake (not on the robot's computer).
    from tqbot_drake.rl.training import train
    return train(args.task, out, envs=args.envs, **common)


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
    if args.out:
        lines.append(f"evaluation.json and plots in {args.out}")
    return "\n".join(lines)


def cmd_experiment(args) -> dict:
    # Deferred: pydrake (not on the robot's computer), and the [rl] extras.
    from tqbot_drake.experiments.learning import run_experiment
    kwargs = {}
    if args.episodes is not None:
        kwargs["episodes" if args.kind == "feedback" else "episodes_per_speed"] = args.episodes
    if args.run:
        if args.kind != "feedback":
            raise UserError("--run adds runs to the feedback experiment only")
        kwargs["runs"] = {Path(p).name: p for p in args.run}
    report = run_experiment(args.kind, args.evaluate_only, args.out, args.workers,
                            args.max_wall, **kwargs)
    if args.kind == "spine":  # the per-episode rows stay in spine.json
        report = {k: v if k != "gaits" else {
            g: {"summary": d["summary"], "per_speed": d["per_speed"]} for g, d in v.items()}
            for k, v in report.items()}
    return report


def _experiment_text(report, args) -> str:
    if args.kind == "feedback":
        lines = [f"{'arm':>20} {'distance [m]':>16} {'forward [m]':>12} {'falls':>6} "
                 f"{'stability':>9}  forward − constant [95 % CI]"]
        for name, arm in report["arms"].items():
            vs = arm.get("against_constant", {}).get("forward_m")
            ci = (f"{vs['mean']:+.3f} [{vs['ci95'][0]:+.3f}, {vs['ci95'][1]:+.3f}]"
                  if vs else "")
            lines.append(f"{name:>20} {arm['mean_distance_m']:8.2f} ± "
                         f"{arm['std_distance_m']:5.2f} {arm['mean_forward_m']:12.2f} "
                         f"{arm['falls']:>6} {arm['mean_stability_value']:9.3f}  {ci}")
        return "\n".join(lines)
    lines = [f"{'gait':>12} {'arm':>16} {'rmse [m/s]':>10} {'speed':>7} {'falls':>6}"]
    for name, gait in report["gaits"].items():
        for arm, row in gait["summary"].items():
            lines.append(f"{name:>12} {arm:>16} {row['tracking_rmse_mps']:10.3f} "
                         f"{row['mean_speed_mps']:7.3f} {row['falls']:>6}")
    return "\n".join(lines)


def cmd_export_policy(args) -> dict:
    # Deferred: rsl_rl (the optional [rl] extras); pydrake (not on the robot's computer).
    from tqbot_drake.rl.training import export_checkpoint
    return dict(policy=str(export_checkpoint(args.checkpoint, args.out)))


def cmd_prior_search(args) -> dict:
    # Deferred: pydrake (not on the robot's computer), and the [rl] extras.
    from tqbot_drake.experiments.learning import constant_offset_search, write_prior
    scenario_yaml = _scenario_text(args)
    search = constant_offset_search(Path(args.out), args.episodes, args.duration, args.workers,
                                    scenario_yaml=scenario_yaml)
    result = {k: search[k] for k in ("action", "offsets_rad", "score", "mean_forward_m",
                                     "mean_distance_m", "falls")}
    if args.write:
        # Deferred: pydrake (not on the robot's computer).
        from tqbot_drake.rl.tasks import prior_path
        command = (f"tqbot prior-search --episodes {args.episodes} --duration "
                   f"{args.duration:g}" + (f" --scenario {args.scenario}" if args.scenario
                                           else ""))
        result["prior"] = str(write_prior(search, prior_path(args.write), command))
    return result


def cmd_step_check(args) -> dict:
    # Deferred: pydrake (not on the robot's computer), and the [rl] extras.
    from tqbot_drake.experiments.step_check import run_step_check
    from tqbot_drake.rl.tasks import load_config, load_prior, make_task
    config = load_config()
    prior = load_prior(args.prior)
    config["env"]["prior_feedback"] = prior["feedback_rad"]
    constant = make_task("feedback-offset", config).prior_action(config)
    return run_step_check(args.out, {"no_feedback": None, args.prior: constant.tolist()},
                          [1.0 / n for n in args.steps], args.episodes, args.duration,
                          args.shift, args.workers, progress=not args.json)


def _step_check_text(report, args) -> str:
    lines = []
    for arm, entry in report["arms"].items():
        lines.append(f"{arm}:")
        for row in entry["steps"][1:] + [entry["shifted"]]:
            lines.append(f"  {row['label']:>24}: falls {row['falls']} (1 ms "
                         f"{row['reference_falls']}), flips {row['fall_flips']}/"
                         f"{row['episodes']}, distance error median "
                         f"{row['distance_rel_error_median']:.1%}, forward "
                         f"{row['mean_forward_m']:+.3f} m (1 ms "
                         f"{row['reference_mean_forward_m']:+.3f}), "
                         f"{row['wall_per_episode_s']:.1f} s/episode")
    return "\n".join(lines)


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
    p.add_argument("--backend", choices=("local", "ray"), default="local")
    p.add_argument("--address", help="Ray cluster address (ray backend; default: a local Ray)")
    p.add_argument("--seed", type=int, default=None,
                   help="default 0, or the seed of a run's config.yaml given as --config")
    p.add_argument("--max-wall", type=positive_float, default=None,
                   help="[s] stop after the iteration that passes this wall time")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p = add("evaluate", cmd_evaluate, "evaluate a trained policy against a baseline arm on "
            "the same episodes (paired differences with 95 %% bootstrap intervals)",
            text=_evaluate_text)
    p.add_argument("--policy", required=True, help="policy.pt or its run folder")
    p.add_argument("--baseline", default="none",
                   help="none (no feedback), constant (the policy's prior, else the stored "
                   "constant_offsets) or another policy's path")
    p.add_argument("--episodes", type=positive_int, default=5)
    p.add_argument("--terrain", choices=("flat", "rough"), default=None,
                   help="default: the task's (rough for feedback, flat for spine)")
    p.add_argument("--seed", type=int, default=0, help="evaluation terrain/episode seed")
    p.add_argument("--duration", type=positive_float, default=None,
                   help="[s] per episode (default 20)")
    p.add_argument("--out", help="directory for evaluation.json and the plots")
    p.add_argument("--json", action="store_true")
    p = add("experiment", cmd_experiment, "the learning studies: feedback (experiment 3, "
            "rough ground) or spine (experiment 2, speed command); trains, then evaluates",
            text=_experiment_text)
    p.add_argument("kind", choices=("feedback", "spine"))
    p.add_argument("--evaluate-only", action="store_true",
                   help="evaluate the shipped policies/ instead of training new ones")
    p.add_argument("--episodes", type=positive_int, default=None,
                   help="feedback: held-out episodes per arm (50); spine: episodes per speed (2)")
    p.add_argument("--run", action="append", default=None,
                   help="feedback: also evaluate this run folder as an arm (repeatable)")
    p.add_argument("--workers", type=positive_int, default=2)
    p.add_argument("--max-wall", type=positive_float, default=None,
                   help="[s] training budget per policy (shipped: feedback 900, spine 540)")
    p.add_argument("--out", help="default out/experiment_KIND")
    p.add_argument("--json", action="store_true")
    p = add("export-policy", cmd_export_policy, "export a PPO checkpoint (model_*.pt or a run "
            "folder) as a deployable policy.pt (TorchScript)", text=lambda r, a: r["policy"])
    p.add_argument("checkpoint", help="model_<it>.pt, or a run folder (its model_latest.pt)")
    p.add_argument("--out", help="the policy file (default policy.pt beside the checkpoint)")
    p.add_argument("--json", action="store_true")
    p = add("prior-search", cmd_prior_search, "the best constant offsets for the feedback "
            "tasks: a grouped coordinate search scored by net forward displacement",
            text=lambda r, a: aligned(r, 16))
    p.add_argument("--episodes", type=positive_int, default=8, help="episodes per candidate")
    p.add_argument("--duration", type=positive_float, default=20.0, help="[s] per episode")
    p.add_argument("--workers", type=positive_int, default=2)
    p.add_argument("--out", default="out/prior_search", help="resumable cells")
    p.add_argument("--write", help="keep the result as this prior (a name in "
                   "tqbot_drake/rl/priors, or a .json path)")
    p.add_argument("--json", action="store_true")
    p = add("step-check", cmd_step_check, "which plant step keeps the rough-ground evaluation "
            "episodes' outcomes: the same episodes at each step against 1 ms",
            text=_step_check_text)
    p.add_argument("--steps", type=positive_float, nargs="+", default=[1000, 600, 500, 300],
                   help="plant steps as steps per second (the first is the reference)")
    p.add_argument("--prior", default="constant_offsets", help="the constant arm's prior")
    p.add_argument("--episodes", type=positive_int, default=20)
    p.add_argument("--duration", type=positive_float, default=20.0, help="[s] per episode")
    p.add_argument("--shift", type=positive_float, default=0.001,
                   help="[m] the reference step's start shift (the episodes' own sensitivity)")
    p.add_argument("--workers", type=positive_int, default=2)
    p.add_argument("--out", default="out/step_check")
    p.add_argument("--json", action="store_true")


__all__ = ["register", "cmd_train", "cmd_evaluate", "cmd_experiment", "cmd_export_policy",
           "cmd_prior_search", "cmd_step_check"]
