"""`tqbot evaluate`: a trained policy against the same gait without it, on the same terrains.

Both arms run the deployed diagram — the policy is the `PolicySystem` LeafSystem with the
checkpoint's actor inside (`TqbotEnv(actor=...)`); the baseline is the same diagram with zero
feedback — over the same episodes: the same rough tiles (terrain seeds from a stream training
never uses), start places, headings and commands.
"""

import json
from pathlib import Path

import numpy as np

from tqbot_drake.atomic import write_text_atomic

EVAL_TERRAIN_SEED = 10 ** 9  # training envs use 1000·seed + i: never this range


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


def _run(env, episodes: int, seed: int, external: bool):
    results, joints = [], None
    for i in range(episodes):
        env.reset(seed=1000 * seed + i)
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
             scenario=None, out: str | Path | None = None, duration: float | None = None):
    """Evaluates a checkpoint (file or folder); returns {"policy", "baseline", "episodes"}."""
    import copy

    from tqbot_drake.rl.env import TqbotEnv
    from tqbot_drake.rl.policy import TorchActor, checkpoint_path, load_checkpoint
    from tqbot_drake.rl.tasks import ConfigError
    if episodes < 1:
        raise ConfigError(f"--episodes must be at least 1, got {episodes}")
    path = checkpoint_path(policy)
    checkpoint = load_checkpoint(path)
    info = checkpoint["infos"]
    config = copy.deepcopy(info["config"])
    if duration is not None:
        if not duration > 0:
            raise ConfigError(f"--duration must be positive, got {duration}")
        config["env"]["episode_s"] = float(duration)
    kwargs = dict(task=info["task"], scenario=scenario, config=config, terrain=terrain,
                  terrain_seed=EVAL_TERRAIN_SEED + seed)
    with_policy, joints_policy = _run(TqbotEnv(actor=TorchActor(checkpoint), **kwargs),
                                      episodes, seed, external=False)
    baseline, joints_baseline = _run(TqbotEnv(**kwargs), episodes, seed, external=True)
    result = dict(policy=aggregate(with_policy), baseline=aggregate(baseline),
                  episodes=[dict(policy=p, baseline=b) for p, b in zip(with_policy, baseline)],
                  checkpoint=str(path), task=info["task"],
                  terrain=terrain or ("rough" if info["task"].startswith("feedback") else "flat"))
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        write_text_atomic(out / "evaluation.json", json.dumps(result, indent=2) + "\n")
        plot_evaluation(result, path.parent, joints_policy, joints_baseline, out)
    return result


def plot_evaluation(result, run_dir: Path, joints_policy, joints_baseline, out: Path):
    """learning_curve.png (from the run's history.json, if any), reward_terms.png and
    joint_trajectories.png (first episode, left-front leg, with and without the policy)."""
    import matplotlib
    matplotlib.use("Agg")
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
           label="no feedback")
    ax.set_xticks(x, terms, rotation=30, ha="right")
    ax.set(ylabel="mean episode sum")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "reward_terms.png", dpi=100)
    plt.close(fig)
    fig, axes = plt.subplots(3, 1, figsize=(7, 6), sharex=True)
    for label, trace in (("policy", joints_policy), ("no feedback", joints_baseline)):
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


__all__ = ["evaluate", "aggregate", "plot_evaluation", "EVAL_TERRAIN_SEED"]
