"""Training with rsl-rl-lib's PPO on many cores (worker processes) or many machines (Ray).

The PPO is rsl-rl-lib's (`OnPolicyRunner`, `PPO`, `RolloutStorage`, `MLPModel`): nothing here
computes a PPO loss. What lives here is how experience reaches it:

* ``local`` backend: `LocalVecEnv`, an rsl-rl `VecEnv` over worker processes, each holding
  several `TqbotEnv` (an `EnvGroup`; the equivalent of gymnasium's AsyncVectorEnv, but with many
  envs per process, so ``--envs 16 --workers 2`` runs 8 envs on each core) and pinned to a core
  of its own (round-robin over the CPUs this process may use). The learner samples actions; a
  step is one round trip per worker;
* ``ray`` backend: `RayCollector`, Ray actors each building their own `EnvGroup` (Drake objects
  do not pickle) and a copy of the actor and critic. Per iteration the learner sends the weights
  once and each actor returns a whole rollout fragment (observations, actions, log-probs,
  distribution parameters, values, rewards, dones, time-outs) that is fed to rsl-rl's storage
  in step order through `PPO.process_env_step`, exactly as `OnPolicyRunner.learn` would.

`train` runs one iteration at a time and after each writes ``model_latest.pt`` atomically (a
temporary file renamed over it), keeping ``model_<it>.pt`` every ``save_interval``: a killed
training resumes (``resume=True``) from the last finished iteration, with the optimizer's
state, the learning rate and the iteration count. Episodes in flight when it stopped are lost
(they are not part of any finished iteration).
"""

import contextlib
import io
import json
import multiprocessing as mp
import os
import time
from pathlib import Path

import numpy as np
import yaml
from rsl_rl.env import VecEnv
from rsl_rl.runners import OnPolicyRunner
from tqdm import tqdm

from tqbot_drake.atomic import write_text_atomic
from tqbot_drake.rl.envgroup import (
    EnvGroup,
    build_model,
    env_seeds,
    make_models_cfg,
    scatter,
    scatter_obs,
    serve_env_group,
    split_envs,
)
from tqbot_drake.rl.policy import POLICY_FILE, save_policy_file
from tqbot_drake.rl.tasks import ConfigError, make_task, run_configuration, upgrade_config

CHECKPOINT = "model_latest.pt"


# --- the rsl-rl VecEnv over worker processes ---------------------------------------------------

class TqbotVecEnvBase(VecEnv):
    """The `VecEnv` attributes of `num_envs` envs of a task, and their observations."""

    def _set_shape(self, task, config, num_envs):
        # Deferred: torch (the optional [rl] extras).
        import torch

        self.task = make_task(task, config)
        self.num_envs, self.num_actions = num_envs, self.task.num_actions
        self.max_episode_length = int(round(config["env"]["episode_s"]
                                            * config["env"]["policy_rate_hz"]))
        self.episode_length_buf = torch.zeros(num_envs, dtype=torch.long)
        self.device, self.cfg = "cpu", config["env"]

    def _tensordict(self, obs):
        # Deferred: tensordict, torch (the optional [rl] extras).
        import torch
        from tensordict import TensorDict
        return TensorDict({k: torch.from_numpy(v) for k, v in obs.items()},
                          batch_size=[self.num_envs])

    def get_observations(self):
        return self._tensordict(self._obs)


class LocalVecEnv(TqbotVecEnvBase):
    """rsl-rl's `VecEnv` over `EnvGroup` worker processes (module docstring)."""

    def __init__(self, task, config, num_envs: int, workers: int, seed: int = 0,
                 scenario_yaml: str | None = None, terrain: str | None = None):
        self._set_shape(task, config, num_envs)
        self._slices = split_envs(num_envs, workers)
        context = mp.get_context("spawn")
        self._pipes, self._processes = [], []
        cpus = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
        for w, indices in enumerate(self._slices):
            parent, child = context.Pipe()
            process = context.Process(target=serve_env_group, daemon=True, args=(
                child, (task, config, scenario_yaml, env_seeds(seed, indices), terrain),
                cpus[w % len(cpus)] if cpus else None))
            process.start()
            child.close()
            self._pipes.append(parent)
            self._processes.append(process)
        for pipe in self._pipes:
            self._receive(pipe)
        self._obs = scatter_obs(self._slices, num_envs,
                                self._gather("reset", [()] * len(self._pipes)))

    def _receive(self, pipe):
        try:
            status, payload = pipe.recv()
        except EOFError:
            self.close()
            raise RuntimeError("a training worker process died (killed, or out of memory)")
        if status == "error":
            self.close()
            raise RuntimeError(f"a training worker failed: {payload}")
        return payload

    def _gather(self, command, payloads):
        for pipe, payload in zip(self._pipes, payloads):
            pipe.send((command, payload))
        return [self._receive(pipe) for pipe in self._pipes]

    def step(self, actions):
        # Deferred: torch (the optional [rl] extras).
        import torch
        actions = actions.detach().cpu().numpy()
        results = self._gather("step", [(actions[indices],) for indices in self._slices])
        observations, *arrays, episodes = zip(*results)  # each a tuple over the workers
        self._obs = scatter_obs(self._slices, self.num_envs, observations)
        rewards, dones, time_outs = (scatter(self._slices, self.num_envs, a) for a in arrays)
        episodes = [e for worker in episodes for e in worker]
        self.episode_length_buf += 1
        self.episode_length_buf[torch.from_numpy(dones)] = 0
        extras = {"time_outs": torch.from_numpy(time_outs.astype(np.float32))}
        if episodes:
            extras["episode"] = episode_log(episodes)
        return (self._tensordict(self._obs), torch.from_numpy(rewards),
                torch.from_numpy(dones.astype(np.float32)), extras)

    def close(self):
        for pipe in self._pipes:
            with contextlib.suppress(BrokenPipeError, OSError):
                pipe.send(("close", ()))
        for process in self._processes:
            process.join(timeout=5)
            if process.is_alive():
                process.kill()
        self._pipes, self._processes = [], []


def episode_log(episodes) -> dict:
    """rsl-rl's ``extras["episode"]``: per finished episode, each reward term and metric."""
    # Deferred: torch (the optional [rl] extras).
    import torch
    log = {}
    for name in episodes[0]["terms"]:
        log[f"Reward/{name}"] = torch.tensor([e["terms"][name] for e in episodes])
    for key in ("distance_m", "forward_m", "duration_s"):
        log[f"Metrics/{key}"] = torch.tensor([float(e[key]) for e in episodes])
    log["Metrics/fell"] = torch.tensor([float(e["fell"]) for e in episodes])
    return log


# --- the Ray backend ---------------------------------------------------------------------------

class RayCollector:
    """Ray actors, each an `EnvGroup` of its own, returning whole rollout fragments."""

    def __init__(self, task, config, num_envs: int, workers: int, seed: int = 0,
                 scenario_yaml: str | None = None, terrain: str | None = None,
                 address: str | None = None):
        # Deferred: ray (the optional [rl] extras).
        import ray
        self._ray = ray
        if not ray.is_initialized():
            if address:
                ray.init(address=address, log_to_driver=False)
            else:
                ray.init(address="local", num_cpus=max(1, min(workers, os.cpu_count() or 1)),
                         include_dashboard=False, log_to_driver=False)
        remote = ray.remote(num_cpus=1)(EnvGroup)
        self._slices = split_envs(num_envs, workers)
        self.actors = [remote.remote(task, config, scenario_yaml, env_seeds(seed, indices),
                                     terrain) for indices in self._slices]
        self.num_envs = num_envs
        self.obs = scatter_obs(self._slices, num_envs,
                               ray.get([a.reset.remote() for a in self.actors]))

    def collect(self, alg, logger, cfg, steps: int, num_actions: int):
        """One iteration's rollout into `alg`'s storage; returns the last observations."""
        # Deferred: tensordict, torch (the optional [rl] extras).
        import torch
        from tensordict import TensorDict
        weights = self._ray.put(dict(actor=alg._raw_actor.state_dict(),
                                     critic=alg._raw_critic.state_dict(),
                                     cfg=make_models_cfg({"ppo": cfg}), num_actions=num_actions))
        fragments = self._ray.get([a.rollout.remote(weights, steps) for a in self.actors])
        n, slices = self.num_envs, self._slices

        def gather(parts):  # (steps, envs, ...) over all envs, as a tensor
            return torch.from_numpy(scatter(slices, n, parts, axis=1))

        data = {k: gather([f[k] for f in fragments]) for k in (
            "obs_policy", "obs_privileged", "actions", "log_prob", "values", "rewards",
            "dones", "time_outs")}
        params = [gather([f["params"][i] for f in fragments])
                  for i in range(len(fragments[0]["params"]))]

        def obs_at(t):
            return TensorDict({"policy": data["obs_policy"][t],
                               "privileged": data["obs_privileged"][t]}, batch_size=[n])

        for t in range(steps):
            transition = alg.transition
            transition.hidden_states = (None, None)
            transition.observations = obs_at(t)
            transition.actions = data["actions"][t]
            transition.values = data["values"][t]
            transition.actions_log_prob = data["log_prob"][t]
            transition.distribution_params = tuple(p[t] for p in params)
            rewards, dones = data["rewards"][t], data["dones"][t].float()
            extras = {"time_outs": data["time_outs"][t].float()}
            episodes = [e for f in fragments for e in f["episodes"][t]]
            if episodes:
                extras["episode"] = episode_log(episodes)
            # The next observation is only read by RND, which this training does not use.
            alg.process_env_step(obs_at(t + 1) if t + 1 < steps else None, rewards, dones,
                                 extras)
            logger.process_env_step(rewards, dones, extras, None)
        self.obs = scatter_obs(slices, n, [f["last_obs"] for f in fragments])
        return TensorDict({k: torch.from_numpy(v) for k, v in self.obs.items()},
                          batch_size=[n])

    def close(self):
        for actor in self.actors:
            self._ray.kill(actor)
        self.actors = []


class _ShapeEnv(TqbotVecEnvBase):
    """What `OnPolicyRunner` reads at construction, for the Ray backend's runner."""

    def __init__(self, obs, task, config, num_envs):
        self._set_shape(task, config, num_envs)
        self._obs = obs

    def step(self, actions):  # pragma: no cover — the Ray backend never steps through here
        raise RuntimeError("the Ray backend collects fragments; it does not step a VecEnv")


# --- the training loop -------------------------------------------------------------------------

def save_checkpoint(runner, path: Path, infos: dict) -> None:
    """`OnPolicyRunner.save` to a temporary file, renamed over `path` (atomic)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    runner.save(str(tmp), infos=infos)
    os.replace(tmp, path)


def zero_last_layer(actor, num_actions: int) -> None:
    """Zeroes the mean rows of the actor's last linear layer: the learned part of the action
    starts at exactly zero (the prior's residual; Silver et al. 2018)."""
    # Deferred: torch (the optional [rl] extras).
    import torch
    last = [m for m in actor.mlp.modules() if isinstance(m, torch.nn.Linear)][-1]
    with torch.no_grad():
        last.weight[:num_actions].zero_()
        last.bias[:num_actions].zero_()


def export_actor(actor, path: Path, infos: dict, iteration: int, env_steps: int) -> None:
    """``policy.pt``: the rsl-rl actor (normaliser, MLP, deterministic mean) as TorchScript
    with the run's task and configuration: what deployment loads, with torch alone."""
    metadata = dict(task=infos["task"], config=infos["config"],
                    num_actions=int(infos["num_actions"]),
                    observation_size=int(infos["observation_sizes"]["policy"]),
                    learner="ppo", iteration=int(iteration), env_steps=int(env_steps))
    save_policy_file(actor.as_jit(), path, metadata)


def read_checkpoint(checkpoint, label: str = "") -> tuple[Path, dict, dict]:
    """(path, data, infos) of a PPO checkpoint (``model_*.pt``, or a run folder's
    ``model_latest.pt``), refused with a clear error when it is missing or not ours;
    ``label`` prefixes the errors (the option that named it)."""
    # Deferred: torch (the optional [rl] extras).
    import torch
    path = Path(checkpoint)
    if path.is_dir():
        path = path / CHECKPOINT
    if not path.is_file():
        raise FileNotFoundError(f"{label}no PPO checkpoint at {path}")
    try:
        data = torch.load(path, weights_only=False, map_location="cpu")
    except Exception as e:  # noqa: BLE001 — torch raises many types for a bad file
        raise ConfigError(f"{label}{path} is not a readable torch checkpoint: {e}") from e
    info = data.get("infos") if isinstance(data, dict) else None
    if not isinstance(info, dict) or "task" not in info or "actor_state_dict" not in data:
        raise ConfigError(f"{label}{path} is not a tqbot PPO checkpoint (written by "
                          "`tqbot train`)")
    return path, data, info


def export_checkpoint(checkpoint, out: Path | None = None) -> Path:
    """Exports a PPO checkpoint (``model_*.pt``, or a run folder's ``model_latest.pt``) as a
    policy file (default: ``policy.pt`` beside it); returns its path."""
    path, data, info = read_checkpoint(checkpoint)
    info = dict(info, config=upgrade_config(info["config"]))
    model = build_model(make_models_cfg(info["config"]), "actor", info["observation_sizes"],
                        info["num_actions"])
    model.load_state_dict(data["actor_state_dict"])
    model.eval()
    out = Path(out) if out is not None else path.with_name(POLICY_FILE)
    export_actor(model, out, info, data.get("iter", info.get("history_tail", {}).get(
        "iteration", -1)), info.get("history_tail", {}).get("env_steps", 0))
    return out


def train(task: str, out: str | Path, *, envs: int = 2, workers: int = 1, iterations: int = 10,
          config: dict | None = None, config_path: str | None = None, resume: bool = False,
          backend: str = "local", address: str | None = None, seed: int = 0,
          scenario_yaml: str | None = None, progress: bool = True, max_wall_s: float | None = None,
          init_from: str | Path | None = None):
    """Trains `task` for `iterations` more PPO iterations; returns the summary dict.

    With `resume` the run in `out` continues from ``model_latest.pt`` with the configuration
    saved there (a different `config` or `config_path` is refused). `init_from` (a PPO run
    folder or checkpoint of the same task and observation) starts a new run in `out` from
    that run's actor and critic (its observation normalisers and action std included; a fresh
    optimiser, iteration 0) under this run's own configuration and scenario: fine-tuning,
    e.g. with another reward or on the other engine. It is recorded in ``config.yaml``
    (``init_from``: the source, its iteration and env steps).
    """
    # Deferred: torch (the optional [rl] extras).
    import torch

    torch.set_num_threads(1)
    out = Path(out)
    saved = out / "config.yaml"
    if init_from is not None and resume:
        raise ConfigError("--init-from starts a new run; --resume continues one: pass one")
    config, run = run_configuration(task, out, config, config_path, resume, CHECKPOINT)
    source = _init_source(init_from, task) if init_from is not None else None
    if run is not None:
        seed, envs, scenario_yaml = run["seed"], run["envs"], run["scenario"]
    else:
        out.mkdir(parents=True, exist_ok=True)
        record = dict(task=task, seed=seed, envs=envs, scenario=scenario_yaml, config=config)
        if source is not None:
            record["init_from"] = source["record"]
        write_text_atomic(saved, yaml.safe_dump(record, sort_keys=False))
    task_spec = make_task(task, config)
    if iterations < 0:
        raise ConfigError(f"iterations must not be negative, got {iterations}")
    torch.manual_seed(seed)
    cfg = make_models_cfg(config)
    if backend == "local":
        env = LocalVecEnv(task, config, envs, workers, seed, scenario_yaml)
        collector = None
    elif backend == "ray":
        collector = RayCollector(task, config, envs, workers, seed, scenario_yaml,
                                 address=address)
        env = _ShapeEnv(collector.obs, task, config, envs)
    else:
        raise ConfigError(f"unknown backend {backend!r} (local or ray)")
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            runner = OnPolicyRunner(env, cfg, log_dir=str(out), device="cpu")
        if resume:
            runner.load(str(out / CHECKPOINT))
            runner.current_learning_iteration += 1
        elif source is not None:
            _load_init(runner, source)
        elif config["env"].get("prior_feedback") is not None:
            zero_last_layer(runner.alg.get_policy(), task_spec.num_actions)
        infos = dict(task=task, config=config, num_actions=task_spec.num_actions,
                     observation_sizes={k: int(v.shape[-1])
                                        for k, v in env.get_observations().items()},
                     seed=seed, learner="ppo")
        summary = _learn(runner, env, collector, cfg, iterations, out, infos, progress,
                         task_spec.num_actions, max_wall_s)
    finally:
        env.close() if collector is None else collector.close()
    write_text_atomic(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    return summary


def _init_source(init_from, task: str) -> dict:
    """The checkpoint `train(init_from=...)` starts from, checked: {data, path, record}."""
    path, data, info = read_checkpoint(init_from, "--init-from: ")
    if info["task"] != task:
        raise ConfigError(f"--init-from: {path} trains {info['task']}, not {task}")
    tail = info.get("history_tail", {})
    record = dict(checkpoint=str(path), iteration=int(data.get("iter", tail.get("iteration", -1))),
                  env_steps=int(tail.get("env_steps", 0)))
    return dict(data=data, path=path, record=record,
                observation_sizes=info.get("observation_sizes"))


def _load_init(runner, source: dict) -> None:
    """Loads `source`'s actor and critic into `runner` (not its optimiser or iteration)."""
    try:
        runner.alg.load(source["data"], {"actor": True, "critic": True}, True)
    except RuntimeError as e:  # a state dict of other shapes
        raise ConfigError(f"--init-from: {source['path']} does not fit this run's networks "
                          f"(its observation sizes {source['observation_sizes']}): {e}") from e


def _learn(runner, env, collector, cfg, iterations, out, infos, progress, num_actions,
           max_wall_s):
    # Deferred: torch (the optional [rl] extras).
    import torch
    alg, logger = runner.alg, runner.logger
    steps = cfg["num_steps_per_env"]
    alg.train_mode()
    logger.init_logging_writer()
    history_path = out / "history.json"
    history = json.loads(history_path.read_text()) if history_path.exists() else []
    start_it = runner.current_learning_iteration
    # A run killed between writing its history and its checkpoint resumes from the checkpoint.
    history = [h for h in history if h["iteration"] < start_it]
    obs = env.get_observations()
    started = time.perf_counter()
    bar = tqdm(range(start_it, start_it + iterations), desc=infos["task"], unit="it",
               disable=not progress)
    for it in bar:
        t0 = time.perf_counter()
        if collector is None:
            with torch.inference_mode():
                for _ in range(steps):
                    actions = alg.act(obs)
                    obs, rewards, dones, extras = env.step(actions)
                    alg.process_env_step(obs, rewards, dones, extras)
                    logger.process_env_step(rewards, dones, extras, None)
        else:
            with torch.inference_mode():
                obs = collector.collect(alg, logger, cfg, steps, num_actions)
        with torch.inference_mode():
            alg.compute_returns(obs)
        collect = time.perf_counter() - t0
        losses = alg.update()
        learn = time.perf_counter() - t0 - collect
        runner.current_learning_iteration = it
        mean_reward = (float(np.mean(logger.rewbuffer)) if len(logger.rewbuffer) else None)
        with contextlib.redirect_stdout(io.StringIO()):
            logger.log(it=it, start_it=start_it, total_it=start_it + iterations,
                       collect_time=collect, learn_time=learn, loss_dict=losses,
                       learning_rate=alg.learning_rate,
                       action_std=alg.get_policy().output_std, rnd_weight=None)
        previous = history[-1] if history else dict(env_steps=0, wall_s=0.0)
        record = dict(iteration=it, env_steps=previous["env_steps"] + steps * env.num_envs,
                      wall_s=previous["wall_s"] + collect + learn, mean_reward=mean_reward,
                      mean_episode_length=(float(np.mean(logger.lenbuffer))
                                           if len(logger.lenbuffer) else None),
                      steps_per_s=steps * env.num_envs / (collect + learn),
                      learning_rate=float(alg.learning_rate),
                      losses={k: float(v) for k, v in losses.items()})
        history.append(record)
        write_text_atomic(history_path, json.dumps(history) + "\n")
        save_checkpoint(runner, out / CHECKPOINT, infos | dict(history_tail=record))
        export_actor(runner.alg.get_policy(), out / POLICY_FILE, infos, it, record["env_steps"])
        if it % cfg["save_interval"] == 0:
            save_checkpoint(runner, out / f"model_{it}.pt", infos)
        bar.set_postfix(reward=f"{mean_reward:.3f}" if mean_reward is not None else "-",
                        steps_s=f"{record['steps_per_s']:.0f}")
        if max_wall_s is not None and time.perf_counter() - started > max_wall_s:
            break
    logger.stop_logging_writer()
    last = history[-1] if history else {}
    return dict(task=infos["task"], iterations=len(history),
                last_iteration=runner.current_learning_iteration,
                env_steps=last.get("env_steps", 0),
                wall_time_s=last.get("wall_s", 0.0),
                session_wall_s=time.perf_counter() - started,
                final_mean_reward=last.get("mean_reward"), checkpoint=str(out / CHECKPOINT))


__all__ = ["train", "export_checkpoint", "read_checkpoint", "export_actor", "zero_last_layer",
           "LocalVecEnv", "RayCollector", "save_checkpoint", "episode_log", "CHECKPOINT"]
