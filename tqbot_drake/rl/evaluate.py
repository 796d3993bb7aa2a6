"""`tqbot evaluate`: a trained policy against the same gait without it, on the same terrains.

Both arms run the deployed diagram — the policy is the `PolicySystem` LeafSystem with the
checkpoint's actor inside (`make_env(actor=...)`: `TqbotEnv`, or `FastTqbotEnv` on MuJoCo); the
baseline is the same diagram with zero feedback — over the same episodes: the same rough tiles
(terrain seeds from a stream training never uses), start places, headings and commands.
"""

import copy
import json
from pathlib import Path

import numpy as np

from tqbot_drake.atomic import write_text_atomic
from tqbot_drake.rl.fast_env import make_env
from tqbot_drake.rl.policy import TorchActor, load_policy_file, policy_file
from tqbot_drake.rl.tasks import ConfigError, load_prior, make_task

EVAL_TERRAIN_SEED = 10 ** 9  # training envs use 1000·seed + i: never this range
# Consecutive evaluation episodes share a tile (at their own start places and headings): a
# redraw moves every block through SceneGraph.ChangeShape, whose cost grows with the number
# of anchored geometries — measured 2.0 s a 48 × 48 tile on a quiet machine and 26 s with both
# cores busy, against 3-8 s for a whole 20 s episode. 10 per tile: 50 episodes on 5 tiles.
EPISODES_PER_TILE = 10


def evaluation_config(config: dict) -> dict:
    """A policy's (or a constant arm's) learning configuration made fit for evaluation: a deep
    copy with the terrain curriculum off, so every episode walks on the tile's full block
    heights (or on the ``terrain_scale`` its reset sets), whatever the arm did before.

    The curriculum is a training device. Left on, an evaluation env lowers its own blocks after
    each of its arm's falls (and raises them after its good episodes), so two arms on "the same
    episodes" walk on different ground, and an arm that falls more is measured on easier
    blocks. Found 2026-12-24: every shipped or tried policy trained with the curriculum on
    (``feedback_full``, its fine-tunes, ``feedback_swing_es``) had been evaluated at 0.2-0.8 of
    the blocks' height against constant arms at the full ±5 cm. `compare_arms` refuses pairs
    whose ground differs."""
    config = copy.deepcopy(config)
    env = config.setdefault("env", {})
    env["curriculum"] = dict(env.get("curriculum") or {}, enabled=False)
    return config


def check_paired(arm, baseline) -> None:
    """Raises ValueError unless ``arm`` and ``baseline`` are the same episodes: as many, and
    each pair on the same tile, block scale, start heading and command (the episode summaries'
    own record of their ground)."""
    if len(arm) != len(baseline):
        raise ValueError(f"paired comparison: {len(arm)} episodes against {len(baseline)}")
    for i, (a, b) in enumerate(zip(arm, baseline)):
        for key in ("tile", "terrain_scale", "heading", "command"):
            if key in a and key in b and a[key] != b[key]:
                raise ValueError(
                    f"paired comparison: episode {i} differs in {key} ({a[key]!r} against "
                    f"{b[key]!r}): the arms did not walk the same episodes (an evaluation env "
                    "with the terrain curriculum on? see evaluation_config)")


def episode_reset(seed: int, i: int, per_tile: int = EPISODES_PER_TILE) -> tuple[int, dict]:
    """(reset seed, reset options) of evaluation episode ``i``: its own start place and
    heading, on tile ``i // per_tile`` of the evaluation stream ``seed``."""
    return 1000 * int(seed) + int(i), {"tile_seed": int(i) // int(per_tile)}


def aggregate(episodes) -> dict:
    """The summary of a list of `TqbotEnv.episode_summary` dicts."""
    distance = np.array([e["distance_m"] for e in episodes])
    return dict(episodes=len(episodes), mean_distance_m=float(distance.mean()),
                std_distance_m=float(distance.std()),
                mean_forward_m=float(np.mean([e["forward_m"] for e in episodes])),
                mean_stability_value=float(np.nanmean([e["stability_value"] for e in episodes])),
                falls=int(sum(e["fell"] for e in episodes)),
                mean_reward=float(np.mean([e["reward"] for e in episodes])),
                mean_terms={k: float(np.mean([e["terms"][k] for e in episodes]))
                            for k in episodes[0]["terms"]})


def paired_difference(arm, baseline, key: str, resamples: int = 10000, seed: int = 0) -> dict:
    """The paired difference arm − baseline of an episode metric (``key``: ``forward_m``,
    ``distance_m``) over the same episodes: its mean, a 95 % percentile-bootstrap interval of
    the mean (``resamples`` resamples of the episodes, seeded), and in how many episodes the
    arm was ahead."""
    a = np.array([e[key] for e in arm], dtype=float)
    b = np.array([e[key] for e in baseline], dtype=float)
    if a.shape != b.shape or not len(a):
        raise ValueError(f"paired episodes differ in number: {len(a)} and {len(b)}")
    d = a - b
    rng = np.random.default_rng(seed)
    means = d[rng.integers(0, len(d), (resamples, len(d)))].mean(axis=1)
    low, high = np.percentile(means, [2.5, 97.5])
    return dict(mean=float(d.mean()), ci95=[float(low), float(high)],
                std=float(d.std(ddof=1)) if len(d) > 1 else 0.0,
                ahead=int((d > 0).sum()), behind=int((d < 0).sum()), episodes=len(d))


def speed_slope(commands, achieved) -> tuple[float, float]:
    """(slope, its standard error) of the least-squares line of achieved against commanded
    speed: 1 is perfect tracking, 0 a policy that ignores its command."""
    c, v = np.asarray(commands, dtype=float), np.asarray(achieved, dtype=float)
    if len(c) < 3 or np.ptp(c) == 0:
        return float("nan"), float("nan")
    slope, intercept = np.polyfit(c, v, 1)
    residual = v - (slope * c + intercept)
    se = np.sqrt(residual @ residual / (len(c) - 2) / np.sum((c - c.mean()) ** 2))
    return float(slope), float(se)


def tracking(episodes) -> dict | None:
    """How an arm followed its speed command (a spine task's episodes; None for episodes
    without a command): RMSE and mean |error| of the mean forward speed against the command
    [m/s], and the `speed_slope` of achieved against commanded speed."""
    pairs = [(e["command"], e["mean_speed_mps"]) for e in episodes
             if e.get("command") is not None]
    if len(pairs) != len(episodes) or not pairs:
        return None
    c, v = np.array(pairs, dtype=float).T
    slope, se = speed_slope(c, v)
    return dict(rmse_mps=float(np.sqrt(np.mean((v - c) ** 2))),
                mean_abs_error_mps=float(np.mean(np.abs(v - c))),
                speed_slope=slope, speed_slope_se=se)


def compare_arms(arm, baseline) -> dict:
    """`paired_difference` of net forward displacement and of travel distance, and the falls
    of each arm, over the same episodes (`check_paired`: refused if they are not)."""
    check_paired(arm, baseline)
    return dict(forward_m=paired_difference(arm, baseline, "forward_m"),
                distance_m=paired_difference(arm, baseline, "distance_m"),
                falls=int(sum(e["fell"] for e in arm)),
                baseline_falls=int(sum(e["fell"] for e in baseline)),
                both_fell=int(sum(a["fell"] and b["fell"] for a, b in zip(arm, baseline))))


def evaluation_result(policy_episodes, baseline_episodes, baseline_arm: str, checkpoint,
                      task: str, terrain: str) -> dict:
    """What `tqbot evaluate --json` prints and ``evaluation.json`` holds: each arm's
    `aggregate` (with its `tracking` of the command, for a spine task), the baseline's name,
    `compare_arms` and the paired episodes."""
    result = dict(policy=aggregate(policy_episodes), baseline=aggregate(baseline_episodes),
                  baseline_arm=baseline_arm,
                  comparison=compare_arms(policy_episodes, baseline_episodes),
                  episodes=[dict(policy=a, baseline=b)
                            for a, b in zip(policy_episodes, baseline_episodes)],
                  checkpoint=str(checkpoint), task=task, terrain=terrain)
    for arm, episodes in (("policy", policy_episodes), ("baseline", baseline_episodes)):
        followed = tracking(episodes)
        if followed is not None:  # a speed command: how each arm followed it
            result[arm]["tracking"] = followed
    return result


def _run(env, episodes: int, seed: int, external: bool):
    results, joints = [], None
    for i in range(episodes):
        reset_seed, options = episode_reset(seed, i)
        env.reset(seed=reset_seed, options=options)
        trace = []
        while True:
            _, _, terminated, truncated, info = env.step(
                np.zeros(env.task.num_actions) if external else None)
            if i == 0:
                trace.append((info["time_s"], info["joint_positions"]))
            if terminated or truncated:
                results.append(info["episode"])
                break
        if i == 0:
            joints = trace
    return results, joints


def evaluate(policy, episodes: int = 5, terrain: str | None = None, seed: int = 0,
             scenario=None, out: str | Path | None = None, duration: float | None = None,
             baseline: str = "none"):
    """Evaluates an exported policy (``policy.pt`` or its run folder) against a baseline arm
    on the same episodes; returns {"policy", "baseline", "episodes", "comparison", ...}.

    ``baseline``: ``none`` — the same gait without feedback (zero action, no prior);
    ``constant`` — the constant action of the policy's prior (``env.prior``; for a policy
    trained without one, the stored prior ``constant_offsets``): the learned part removed;
    ``constant:NAME`` — the stored prior NAME as the constant arm (a policy on one prior
    against another: ``constant:constant_offsets``, the constant-offset search's result);
    or the path of another exported policy of the same task.
    """

    # Deferred: gymnasium (the optional [rl] extras); pydrake (not on the robot's computer).
    if episodes < 1:
        raise ConfigError(f"--episodes must be at least 1, got {episodes}")
    path = policy_file(policy)
    _, info = load_policy_file(path)
    config = evaluation_config(info["config"])
    if duration is not None:
        if not duration > 0:
            raise ConfigError(f"--duration must be positive, got {duration}")
        config["env"]["episode_s"] = float(duration)
    kwargs = dict(task=info["task"], scenario=scenario, terrain=terrain,
                  terrain_seed=EVAL_TERRAIN_SEED + seed)
    with_policy, joints_policy = _run(make_env(actor=TorchActor(path), config=config, **kwargs),
                                      episodes, seed, external=False)
    if baseline == "none":
        base_config = copy.deepcopy(config)
        base_config["env"]["prior"], base_config["env"]["prior_feedback"] = "none", None
        label = "no spine motion" if info["task"].startswith("spine") else "no feedback"
        base_env, external = make_env(config=base_config, **kwargs), True
    elif baseline == "constant" or baseline.startswith("constant:"):
        base_config = copy.deepcopy(config)
        name = baseline.partition(":")[2]
        if not name and base_config["env"].get("prior_feedback") is None:
            name = "constant_offsets"
        if name:
            base_config["env"]["prior"] = name
            base_config["env"]["prior_feedback"] = load_prior(name)["feedback_rad"]
        # A feedback prior runs under feedback-all, which acts on every family: the constant
        # offsets are a constant for the amplitude policy too (the same episodes either way).
        feedback_task = make_task(info["task"], config).kind == "feedback"
        base_kwargs = dict(kwargs, task="feedback-all") if feedback_task else kwargs
        base_env, external = make_env(config=base_config, **base_kwargs), True
        label = f"constant ({base_config['env']['prior']})"
    else:
        other = policy_file(baseline)
        _, other_info = load_policy_file(other)
        if other_info["task"] != info["task"]:
            raise ConfigError(f"--baseline {baseline}: a {other_info['task']} policy, not "
                              f"{info['task']}")
        other_config = evaluation_config(other_info["config"])
        other_config["env"]["episode_s"] = config["env"]["episode_s"]
        base_env = make_env(actor=TorchActor(other), config=other_config, **kwargs)
        external, label = False, str(other)
    baseline_episodes, joints_baseline = _run(base_env, episodes, seed, external=external)
    result = evaluation_result(with_policy, baseline_episodes, label, path, info["task"],
                               terrain or ("rough" if info["task"].startswith("feedback")
                                           else "flat"))
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        write_text_atomic(out / "evaluation.json", json.dumps(result, indent=2) + "\n")
        plot_evaluation(result, path.parent, joints_policy, joints_baseline, out)
    return result


def plot_evaluation(result, run_dir: Path, joints_policy, joints_baseline, out: Path):
    """learning_curve.png (from the run's history.json, if any), reward_terms.png and
    joint_trajectories.png (first episode, left-front leg, with and without the policy)."""
    # Deferred: matplotlib (slow to load, only plots need it).
    import matplotlib
    matplotlib.use("Agg")
    # Deferred: matplotlib (slow to load, only plots need it).
    import matplotlib.pyplot as plt
    history = Path(run_dir) / "history.json"
    if history.exists():
        records = json.loads(history.read_text())
        fig, ax = plt.subplots(figsize=(6, 3))
        ax.plot([r["env_steps"] for r in records],
                [np.nan if r["mean_reward"] is None else r["mean_reward"] for r in records])
        ax.set(xlabel="env steps", ylabel="mean episode reward", title=result["task"])
        ax.grid(True)
        fig.tight_layout()
        fig.savefig(out / "learning_curve.png", dpi=100)
        plt.close(fig)
    terms = list(result["policy"]["mean_terms"])
    fig, ax = plt.subplots(figsize=(7, 3))
    x = np.arange(len(terms))
    ax.bar(x - 0.2, [result["policy"]["mean_terms"][k] for k in terms], 0.4, label="policy")
    ax.bar(x + 0.2, [result["baseline"]["mean_terms"][k] for k in terms], 0.4,
           label=result["baseline_arm"])
    ax.set_xticks(x, terms, rotation=30, ha="right")
    ax.set(ylabel="mean episode sum")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "reward_terms.png", dpi=100)
    plt.close(fig)
    fig, axes = plt.subplots(3, 1, figsize=(7, 6), sharex=True)
    for label, trace in (("policy", joints_policy), (result["baseline_arm"], joints_baseline)):
        if not trace:
            continue
        t = np.array([p[0] for p in trace])
        q = np.array([p[1] for p in trace])
        for k, ax in enumerate(axes):
            ax.plot(t, q[:, k], label=label)
    for ax, name in zip(axes, ("LF shoulder", "LF hip", "LF knee")):
        ax.set(ylabel=f"{name} [rad]")
        ax.grid(True)
    axes[0].legend()
    axes[-1].set(xlabel="time [s]")
    fig.tight_layout()
    fig.savefig(out / "joint_trajectories.png", dpi=100)
    plt.close(fig)


__all__ = ["evaluate", "aggregate", "plot_evaluation", "paired_difference", "compare_arms",
           "check_paired", "evaluation_config", "speed_slope", "tracking",
           "evaluation_result", "episode_reset", "EVAL_TERRAIN_SEED", "EPISODES_PER_TILE"]
