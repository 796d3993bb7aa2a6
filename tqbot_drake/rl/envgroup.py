"""Environments for the PPO learner's workers: `EnvGroup` (several `TqbotEnv` in one process),
the worker loop that serves one over a pipe (`serve_env_group`, the ``local`` backend), and the
small helpers that split envs over workers and put their arrays back together.

Kept apart from `tqbot_drake.rl.training` so that a worker process imports only the env: the
training module imports rsl-rl, whose tensordict pulls in ``torch._dynamo`` and sympy — 22 s of
imports on this 2-core machine, paid by every spawned worker before, against 7 s for the env.
rsl-rl, tensordict and torch are imported here only where the Ray backend's actors build
their copy of the actor and critic (`EnvGroup.rollout`).
"""

import copy
import os
import traceback

import numpy as np

from tqbot_drake.cells import die_with_parent
from tqbot_drake.rl.fast_env import make_env
from tqbot_drake.rl.tasks import ConfigError
from tqbot_drake.scenario import load_scenario


def make_models_cfg(config: dict) -> dict:
    """The `OnPolicyRunner` configuration (a deep copy: rsl-rl pops keys from it)."""
    cfg = copy.deepcopy(config["ppo"])
    cfg.setdefault("check_for_nan", True)
    cfg["logger"] = "tensorboard"
    return cfg


def build_model(cfg: dict, name: str, observation_sizes: dict, output_dim: int):
    """rsl-rl's `MLPModel` for ``name`` ("actor" or "critic") as `OnPolicyRunner` builds it,
    from a `make_models_cfg` configuration and the observation groups' sizes."""
    # Deferred: rsl-rl, tensordict, torch (the optional [rl] extras; module docstring).
    import torch
    from rsl_rl.models import MLPModel
    from tensordict import TensorDict
    obs = TensorDict({k: torch.zeros(1, int(n)) for k, n in observation_sizes.items()},
                     batch_size=[1])
    kwargs = {k: v for k, v in cfg[name].items() if k != "class_name"}
    return MLPModel(obs, cfg["obs_groups"], name, output_dim, **kwargs)


def scatter(slices, num_envs: int, parts, axis: int = 0) -> np.ndarray:
    """One array over all envs from per-worker arrays (worker w holds env indices
    ``slices[w]`` along `axis`)."""
    shape = list(parts[0].shape)
    shape[axis] = num_envs
    out = np.empty(shape, parts[0].dtype)
    for indices, part in zip(slices, parts):
        out[(slice(None),) * axis + (indices,)] = part
    return out


def scatter_obs(slices, num_envs: int, parts) -> dict:
    """`scatter` for observation dicts."""
    return {k: scatter(slices, num_envs, [p[k] for p in parts]) for k in parts[0]}


# --- environments in one process ---------------------------------------------------------------

class EnvGroup:
    """Several `TqbotEnv` stepped in turn in one process; finished episodes reset at once (the
    returned observation is the new episode's, rsl-rl's convention)."""

    def __init__(self, task, config, scenario_yaml, seeds, terrain=None):
        scenario = load_scenario(data=scenario_yaml) if scenario_yaml else load_scenario()
        self.envs = [make_env(task, scenario, config, terrain=terrain, terrain_seed=seed,
                              build_seed=seed) for seed in seeds]
        self.seeds = list(seeds)
        self._observations = None
        self._models = None

    def reset(self):
        observations = [env.reset(seed=seed)[0] for env, seed in zip(self.envs, self.seeds)]
        self._observations = stack_obs(observations)
        return self._observations

    def step(self, actions):
        out, rewards, dones, time_outs, episodes = [], [], [], [], []
        for env, action in zip(self.envs, actions):
            observation, reward, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                episodes.append(info["episode"])
                observation, _ = env.reset()
            out.append(observation)
            rewards.append(reward)
            dones.append(terminated or truncated)
            time_outs.append(truncated)
        self._observations = stack_obs(out)
        return (self._observations, np.array(rewards, np.float32), np.array(dones, bool),
                np.array(time_outs, bool), episodes)

    def rollout(self, weights, steps: int):
        """`steps` steps with the learner's actor and critic (Ray backend): a fragment."""
        # Deferred: tensordict, torch (the optional [rl] extras).
        import torch
        from tensordict import TensorDict
        actor, critic = self._ensure_models(weights)
        fragment = {k: [] for k in ("obs_policy", "obs_privileged", "actions", "log_prob",
                                    "params", "values", "rewards", "dones", "time_outs")}
        episodes = []
        with torch.inference_mode():
            for _ in range(steps):
                obs = self._observations
                td = TensorDict({k: torch.from_numpy(v) for k, v in obs.items()},
                                batch_size=[len(self.envs)])
                actions = actor(td, stochastic_output=True)
                fragment["obs_policy"].append(obs["policy"])
                fragment["obs_privileged"].append(obs["privileged"])
                fragment["actions"].append(actions.numpy())
                fragment["log_prob"].append(actor.get_output_log_prob(actions).numpy())
                fragment["params"].append([p.numpy().copy()
                                           for p in actor.output_distribution_params])
                fragment["values"].append(critic(td).numpy())
                _, rewards, dones, time_outs, done_episodes = self.step(actions.numpy())
                fragment["rewards"].append(rewards)
                fragment["dones"].append(dones)
                fragment["time_outs"].append(time_outs)
                episodes.append(done_episodes)
        params = fragment.pop("params")
        fragment = {k: np.stack(v) for k, v in fragment.items()}  # (steps, envs, ...)
        fragment["params"] = [np.stack([p[i] for p in params]) for i in range(len(params[0]))]
        fragment["episodes"] = episodes
        fragment["last_obs"] = self._observations
        return fragment

    def _ensure_models(self, weights):
        if self._models is None:
            # Deferred: torch (the optional [rl] extras), only the Ray backend's actors use it.
            import torch
            torch.set_num_threads(1)  # one core per actor
            sizes = {k: v.shape[-1] for k, v in self._observations.items()}
            self._models = [build_model(weights["cfg"], name, sizes, size) for name, size in
                            (("actor", weights["num_actions"]), ("critic", 1))]
        actor, critic = self._models
        actor.load_state_dict(weights["actor"])
        critic.load_state_dict(weights["critic"])
        actor.eval()
        critic.eval()
        return actor, critic


def stack_obs(observations: list[dict]) -> dict:
    """Per-env observation dicts as one dict of arrays (envs first)."""
    return {k: np.stack([o[k] for o in observations]) for k in observations[0]}


def serve_env_group(conn, args, cpu):
    """A worker process: an `EnvGroup` answering (command, payload) messages, pinned to `cpu`.

    Pinned because the envs step in lockstep: unpinned, Linux wakes both workers on the core
    of the learner that woke them, and two workers of one env each stepped at 11.9 ms instead
    of 7.4 ms (measured, 130 steps, flat trot on this 2-core machine)."""
    die_with_parent()  # a killed training leaves no workers behind (they were seen to stay)
    if cpu is not None:
        os.sched_setaffinity(0, {cpu})
    try:
        group = EnvGroup(*args)
        conn.send(("ready", None))
        while True:
            command, payload = conn.recv()
            if command == "close":
                break
            result = getattr(group, command)(*payload)
            conn.send(("ok", result))
    except KeyboardInterrupt:
        pass
    except Exception as e:  # noqa: BLE001 — reported to the learner, which raises it
        conn.send(("error", f"{type(e).__name__}: {e}\n{traceback.format_exc()}"))
    finally:
        conn.close()


def split_envs(num_envs: int, workers: int) -> list[list[int]]:
    """Env indices per worker, as even as possible."""
    if num_envs < 1 or workers < 1:
        raise ConfigError(f"need at least one env and one worker (got {num_envs}, {workers})")
    workers = min(workers, num_envs)
    return [list(range(num_envs))[w::workers] for w in range(workers)]


def env_seeds(seed: int, indices) -> list[int]:
    """Each env's terrain and build seed in a training run with `seed`."""
    return [1000 * int(seed) + i for i in indices]


__all__ = ["EnvGroup", "serve_env_group", "make_models_cfg", "build_model", "scatter",
           "scatter_obs", "stack_obs", "split_envs", "env_seeds"]
