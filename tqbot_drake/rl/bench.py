"""Learning benchmarks for `tqbot bench` (ratios measured in one run, interleaved)."""

import tempfile
import time
from pathlib import Path

import numpy as np

from tqbot_drake.rl.env import PRIVILEGED_SIZE, TqbotEnv
from tqbot_drake.rl.policy import TorchActor, actor_observation_size
from tqbot_drake.rl.tasks import load_config, make_task


def _env_steps(env, steps: int, seed: int) -> float:
    env.reset(seed=seed)
    zero = np.zeros(env.task.num_actions)
    start = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(zero)
        if terminated or truncated:
            env.reset()
    return time.perf_counter() - start


def _bare(env, steps: int, seed: int) -> float:
    env.reset(seed=seed)
    start = time.perf_counter()
    env.simulator.AdvanceTo(steps * env.dt)
    return time.perf_counter() - start


def bench_env(scenario, steps: int = 100, repeats: int = 3) -> dict:
    """``rl_env_steps_per_s`` (one feedback-offset env on its rough tile, one core) and
    ``rl_env_overhead_ratio`` (the env's wall time per simulated second over the same walking
    diagram advanced bare, trot on flat ground so neither arm falls)."""
    # Deferred: gymnasium (the optional [rl] extras); pydrake (not on the robot's computer).
    rough = TqbotEnv("feedback-offset", scenario)
    rough_walls = [_env_steps(rough, steps, k) for k in range(repeats)]
    flat = TqbotEnv("feedback-offset", scenario, terrain="flat")
    env_walls, bare_walls = [], []
    for k in range(repeats):
        env_walls.append(_env_steps(flat, steps, k))
        bare_walls.append(_bare(flat, steps, k))
    return dict(rl_env_steps_per_s=steps / float(np.median(rough_walls)),
                rl_env_flat_steps_per_s=steps / float(np.median(env_walls)),
                rl_env_overhead_ratio=float(np.median(env_walls) / np.median(bare_walls)))


def bench_vector(steps: int = 100, envs: int = 2, repeats: int = 3) -> dict:
    """``rl_vector_scaling``: `LocalVecEnv` throughput with 2 worker processes over 1, the same
    `envs` flat trot envs either way; both vectors are built first (build time excluded) and
    timed in turn, `repeats` times, medians compared."""
    # Deferred: torch (the optional [rl] extras).
    import torch

    # Deferred: rsl_rl (the optional [rl] extras); pydrake (not on the robot's computer).
    from tqbot_drake.rl.training import LocalVecEnv
    config = load_config()
    vectors = {w: LocalVecEnv("feedback-offset", config, envs, w, terrain="flat")
               for w in (1, 2)}
    walls = {w: [] for w in vectors}
    zero = torch.zeros(envs, vectors[1].num_actions)
    try:
        for _ in range(repeats):
            for workers, vec in vectors.items():
                start = time.perf_counter()
                for _ in range(steps):
                    vec.step(zero)
                walls[workers].append(time.perf_counter() - start)
    finally:
        for vec in vectors.values():
            vec.close()
    rates = {w: steps * envs / float(np.median(walls[w])) for w in walls}
    return dict(rl_vector_steps_per_s_1_worker=rates[1], rl_vector_steps_per_s_2_workers=rates[2],
                rl_vector_scaling=rates[2] / rates[1])


def bench_policy_tick(calls: int = 2000) -> dict:
    """``policy_tick_us``: one inference of the [512, 256, 128] actor (feedback-all: 45
    actions), as the `PolicySystem` runs it (`TorchActor`: one thread, no grad)."""

    # Deferred: gymnasium, rsl_rl (the optional [rl] extras); pydrake (not on the robot's computer).
    from tqbot_drake.rl.training import build_model, export_actor, make_models_cfg
    config = load_config()
    task = make_task("feedback-all", config)
    sizes = {"policy": actor_observation_size(task), "privileged": PRIVILEGED_SIZE}
    model = build_model(make_models_cfg(config), "actor", sizes, task.num_actions)
    with tempfile.TemporaryDirectory() as folder:  # the exported file, as deployment loads it
        path = Path(folder) / "policy.pt"
        export_actor(model, path, dict(task=task.name, config=config, observation_sizes=sizes,
                                       num_actions=task.num_actions), 0, 0)
        actor = TorchActor(path)
    observation = np.random.default_rng(0).standard_normal(sizes["policy"])
    for _ in range(100):
        actor(observation)
    start = time.perf_counter()
    for _ in range(calls):
        actor(observation)
    return dict(policy_tick_us=(time.perf_counter() - start) / calls * 1e6)


def run_rl_benchmarks(scenario, repeats: int = 3, duration: float = 2.0) -> dict:
    """Every learning benchmark; the env timings run `duration` simulated seconds (50 policy
    steps a second, at least 10)."""
    steps = max(10, int(round(duration * 50)))
    results = bench_policy_tick()
    results.update(bench_env(scenario, steps=steps, repeats=repeats))
    results.update(bench_vector(steps=steps, repeats=repeats))
    return results


__all__ = ["run_rl_benchmarks", "bench_env", "bench_vector", "bench_policy_tick"]
