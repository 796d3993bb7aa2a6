"""The thesis's two learning studies (SPEC §6.2 experiments 2 and 3) on the shipped policies.

``tqbot experiment feedback`` — experiment 3, learned feedback on rough ground: the trot with
``offset``, ``amplitude`` and ``all`` feedback (``policies/feedback_*``), the trot without
feedback, and the trot with the best *constant* offset vector, over the same episodes on rough
tiles no training or search ever saw (`EVAL_TERRAIN_SEED`): travel distance, net forward
displacement, stability value and falls; plus the offsets each policy applied per joint.

The constant offsets come from a small grouped coordinate search (`constant_offset_search`) on
tiles of their own (`SEARCH_TERRAIN_SEED`): the 15 offsets in 6 symmetric groups (spine pitch;
the 4 shoulders; front hips; rear hips; front knees; rear knees — roll and yaw offsets would
only turn the robot), each group tried at -1, -0.5, +0.5, +1 of the action scale (0.15 rad)
in turn, keeping a value only if it raises the mean travel distance over the search episodes.

``tqbot experiment spine`` — experiment 2, learned spine motion: for walk, trot, pace and bound
the spine policy (``policies/spine_*``) at commanded speeds across its range against the same
gait with no spine motion, on flat ground: commanded vs achieved speed, tracking error,
stability, falls, and the spine offsets, amplitudes and phases the policy chose per speed.

Without ``--evaluate-only`` both first train their policies afresh (`train_policies`: each
shipped ``config.yaml``'s configuration, seed and env count, the shipped wall-time budget) into
``<out>/policies/`` and evaluate those; with it they evaluate the shipped ``policies/``. Every
evaluated cell is written as it finishes (``cells/*.json`` under the output folder), so a
killed run resumes.
"""

import copy
import datetime
import hashlib
import json
import subprocess
import time
from pathlib import Path

import numpy as np
import yaml

from tqbot_drake.atomic import write_text_atomic
from tqbot_drake.cells import run_study
from tqbot_drake.errors import UserError
from tqbot_drake.rl.es import STATE_FILE, train_es
from tqbot_drake.rl.evaluate import (
    EPISODES_PER_TILE,
    EVAL_TERRAIN_SEED,
    aggregate,
    compare_arms,
    episode_reset,
    evaluation_config,
    evaluation_result,
    plot_evaluation,
    speed_slope,
)
from tqbot_drake.rl.fast_env import make_env
from tqbot_drake.rl.policy import TorchActor, load_policy_file, policy_file
from tqbot_drake.rl.tasks import load_config, load_prior, make_task
from tqbot_drake.scenario import load_scenario

ROOT = Path(__file__).resolve().parent.parent.parent
POLICIES = ROOT / "policies"
FEEDBACK_POLICIES = ("feedback_offset", "feedback_amplitude", "feedback_all", "feedback_full")
SPINE_POLICIES = ("spine_walk", "spine_trot", "spine_pace", "spine_bound")
SEARCH_TERRAIN_SEED = 5 * 10 ** 8  # neither training (1000·seed + i) nor evaluation (1e9)
OFFSET_GROUPS = {"spine_pitch": [1], "shoulders": [3, 4, 5, 6], "front_hips": [7, 9],
                 "rear_hips": [8, 10], "front_knees": [11, 13], "rear_knees": [12, 14]}
SEARCH_VALUES = (-1.0, -0.5, 0.5, 1.0)
FALL_PENALTY_M = 1.0  # [m] per fall in the search's score (the ES learner's es.fall_penalty_m)
OSCILLATOR_NAMES = ("spine roll", "spine pitch", "spine yaw", *(
    f"{leg} {joint}" for joint in ("shoulder", "hip", "knee") for leg in ("LF", "LR", "RF", "RR")))

_ENVS = {}  # per worker process: (task, terrain seed, policy, duration) → TqbotEnv


def _env(task, terrain_seed, policy, duration, terrain=None, scenario_yaml=None,
         flat_top=None):
    # Deferred: gymnasium (the optional [rl] extras); pydrake (not on the robot's computer).
    key = (task, terrain_seed, policy, duration, terrain, scenario_yaml,
           json.dumps(flat_top, sort_keys=True))
    if key not in _ENVS:
        if policy is not None:
            actor = TorchActor(policy)
            config = actor.metadata["config"]
        else:
            config, actor = load_config(), None
        config = evaluation_config(config)  # a copy, the curriculum off
        config["env"]["episode_s"] = float(duration)
        if flat_top is not None:  # the cell's gait waveforms over the policy's own
            config["env"]["flat_top"] = copy.deepcopy(flat_top)
        scenario = load_scenario(data=scenario_yaml) if scenario_yaml else None
        _ENVS[key] = make_env(task=task, scenario=scenario, config=config, terrain=terrain,
                              terrain_seed=terrain_seed, actor=actor)
    return _ENVS[key]


def run_episodes(cell: dict) -> dict:
    """One evaluation cell: ``num_episodes`` episodes of ``task`` with the policy at ``policy``
    (a folder), or a constant action ``constant`` (None: zero, no feedback), from episode
    seeds ``1000·seed + i`` for i from ``first_episode`` (default 0); ``commands`` fixes the
    spine task's speed per episode;
    ``scenario`` (YAML text) layers over the default scenario (e.g. another plant step);
    ``start_shift`` [m] moves every start by (dx, dy) (how sensitive an episode is to it);
    ``flat_top`` ({joint: k}, learning configuration ``env.flat_top``) runs the task's gait
    with flat-topped waveforms, over a policy's own.
    Episodes share tiles as `tqbot evaluate`'s do (`episode_reset`, ``episodes_per_tile``)."""
    env = _env(cell["task"], cell["terrain_seed"], cell.get("policy"), cell["duration"],
               cell.get("terrain"), cell.get("scenario"), cell.get("flat_top"))
    constant = np.zeros(env.task.num_actions) if cell.get("constant") is None else \
        np.asarray(cell["constant"], dtype=float)
    commands = cell.get("commands")
    episodes = []
    started = time.perf_counter()
    first = int(cell.get("first_episode", 0))
    for i in range(first, first + cell["num_episodes"]):
        reset_seed, options = episode_reset(cell["seed"], i,
                                            cell.get("episodes_per_tile", EPISODES_PER_TILE))
        if commands is not None:
            options["command"] = commands[i - first]
        if cell.get("start_shift") is not None:
            options["start_shift"] = cell["start_shift"]
        env.reset(seed=reset_seed, options=options)
        actions, trace = [], []
        while True:
            _, _, terminated, truncated, info = env.step(
                None if cell.get("policy") else constant)
            actions.append(info["action"])
            if i == first:
                trace.append((float(info["time_s"]),
                              np.asarray(info["joint_positions"])[:12].tolist()))
            if terminated or truncated:
                summary = info["episode"]
                summary["mean_action"] = np.mean(actions, axis=0).tolist()
                summary["std_action"] = np.std(actions, axis=0).tolist()
                if i == first:
                    summary["joint_trace"] = trace
                episodes.append(summary)
                break
    return dict(cell, episodes=episodes, wall_s=time.perf_counter() - started)


def _cells_run(cells, out: Path, workers: int) -> dict:
    """Runs the cells not yet finished in ``out/cells`` (a cell naming another checkpoint
    hash is not finished); returns {name: result} for all."""
    rows, _, _ = run_study(out, cells, run_episodes, key="name", workers=workers,
                           progress=False)
    return {row["name"]: row for row in rows}


def _checkpoint_id(folder: Path) -> str:
    """A content hash of the folder's exported policy: a cell of another policy is not
    reused."""

    # Deferred: pydrake (not on the robot's computer).
    return hashlib.sha256(policy_file(folder).read_bytes()).hexdigest()[:16]


def _policy_folder(name: str, root: Path = POLICIES) -> Path:
    folder = Path(root) / name
    if not (folder / "policy.pt").is_file():
        raise UserError(f"no shipped policy {name!r} (policies/{name}/policy.pt): "
                        f"train it with `tqbot experiment ...` without --evaluate-only")
    return folder


def _write_policy_evaluation(folder: Path, task: str, terrain: str, policy_episodes,
                             baseline_episodes, baseline_arm: str) -> None:
    """``evaluation.json`` (the keys of `tqbot evaluate --json`), ``learning_curve.png``,
    ``reward_terms.png`` and ``joint_trajectories.png`` (first episode) in the policy's folder,
    from the experiment's episodes; ``baseline_arm`` names the baseline in both."""
    traces = [[(t, np.asarray(q)) for t, q in eps[0].get("joint_trace", [])]
              for eps in (policy_episodes, baseline_episodes)]

    def strip(episodes):
        return [{k: v for k, v in e.items() if k != "joint_trace"} for e in episodes]
    policy_episodes, baseline_episodes = strip(policy_episodes), strip(baseline_episodes)
    result = evaluation_result(policy_episodes, baseline_episodes, baseline_arm,
                               policy_file(folder), task, terrain)
    write_text_atomic(Path(folder) / "evaluation.json", json.dumps(result, indent=2) + "\n")
    plot_evaluation(result, Path(folder), *traces, Path(folder))


def _summary(episodes) -> dict:
    result = aggregate(episodes)
    distance = np.array([e["distance_m"] for e in episodes])
    result.update(std_forward_m=float(np.std([e["forward_m"] for e in episodes])),
                  mean_duration_s=float(np.mean([e["duration_s"] for e in episodes])),
                  median_distance_m=float(np.median(distance)))
    return result


# -- experiment 3 ---------------------------------------------------------------------------

def search_score(episodes, fall_penalty_m: float = FALL_PENALTY_M) -> float:
    """What the constant search maximises, as the feedback tasks reward it: the mean net
    forward displacement in each episode's start heading [m], minus ``fall_penalty_m`` per
    fall (not the travel distance, which rewards wandering: the distance-scored search's best
    vector travelled 3.5-4.3 m and went 0.07-0.16 m forward)."""
    forward = np.mean([e["forward_m"] for e in episodes])
    falls = np.mean([e["fell"] for e in episodes])
    return float(forward - fall_penalty_m * falls)


def constant_offset_search(out: Path, episodes: int = 8, duration: float = 20.0,
                           workers: int = 2, groups=tuple(OFFSET_GROUPS),
                           scenario_yaml: str | None = None,
                           fall_penalty_m: float = FALL_PENALTY_M) -> dict:
    """The grouped coordinate search of the module docstring, scored by `search_score`;
    returns {"action", "offsets_rad", "feedback_rad", "score", "trials", ...}."""
    task, action = "feedback-offset", np.zeros(15)

    def cell(name, a):
        return dict(name=name, task=task, terrain_seed=SEARCH_TERRAIN_SEED, seed=7,
                    num_episodes=episodes, duration=duration, scenario=scenario_yaml,
                    constant=[float(x) for x in a])

    def trial(group, value, result):
        e = result["episodes"]
        return dict(group=group, value=value, score=search_score(e, fall_penalty_m),
                    mean_forward_m=float(np.mean([x["forward_m"] for x in e])),
                    mean_distance_m=float(np.mean([x["distance_m"] for x in e])),
                    falls=int(sum(x["fell"] for x in e)))
    first = trial("none", 0.0, _cells_run([cell("search_zero", action)], out,
                                          workers)["search_zero"])
    best, trials = first, [first]
    for group in groups:
        indices = OFFSET_GROUPS[group]
        candidates = {}
        for value in SEARCH_VALUES:
            a = action.copy()
            a[indices] = value
            candidates[f"search_{group}_{value:+.1f}"] = (value, a)
        results = _cells_run([cell(n, a) for n, (_, a) in candidates.items()], out, workers)
        for name, (value, a) in candidates.items():
            t = trial(group, value, results[name])
            trials.append(t)
            if t["score"] > best["score"]:
                best, action = t, a
    # Deferred: pydrake (not on the robot's computer).
    config = load_config()  # the search envs' configuration: its action scales
    feedback = make_task(task, config).feedback_map(config) @ action
    return dict(action=action.tolist(), offsets_rad=feedback[:15].tolist(),
                feedback_rad=feedback.tolist(), score=best["score"],
                mean_forward_m=best["mean_forward_m"], mean_distance_m=best["mean_distance_m"],
                falls=best["falls"], trials=trials,
                settings=dict(episodes=episodes, duration_s=duration, groups=list(groups),
                              values=list(SEARCH_VALUES), terrain_seed=SEARCH_TERRAIN_SEED,
                              fall_penalty_m=fall_penalty_m, scenario=scenario_yaml))


def constant_action(feedback, task: str, label: str) -> list[float]:
    """The task's constant action of 45 feedback values [rad] (`Task.prior_action`: refused,
    naming ``label``, beyond the action space or where the task cannot act on them)."""
    config = load_config()
    config["env"]["prior"], config["env"]["prior_feedback"] = label, list(feedback)
    return [float(v) for v in make_task(task, config).prior_action(config)]


def prior_constant(name: str) -> list[float]:
    """The stored prior ``name`` as a constant action of the feedback-all task (which acts on
    every family, so any prior runs: offsets, amplitudes and phases)."""
    return constant_action(load_prior(name)["feedback_rad"], "feedback-all", name)


def stored_search(name: str) -> dict:
    """A stored prior as `constant_offset_search`'s result (the best-constant arm of
    experiment 3 without running the search again: the search is deterministic, and the prior
    file keeps its action, score and trials)."""
    prior = load_prior(name)
    feedback = [float(v) for v in prior["feedback_rad"]]
    return dict(action=constant_action(feedback, "feedback-offset", name),
                offsets_rad=feedback[:15], feedback_rad=feedback,
                score=prior.get("score"), mean_forward_m=prior.get("mean_forward_m"),
                mean_distance_m=prior.get("mean_distance_m"), falls=prior.get("falls"),
                trials=prior.get("trials", []),
                settings=dict(prior=name, source=prior.get("source")))


def write_prior(search: dict, path: Path, command: str) -> Path:
    """Keeps a search's result as a prior file (`tqbot_drake.rl.tasks.load_prior`): the 45
    feedback values [rad], and where they came from (the command, its settings, every trial,
    the code's commit)."""
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True,
                                text=True, timeout=10).stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        commit = None
    prior = dict(kind="feedback", gait="trot", feedback_rad=search["feedback_rad"],
                 action=search["action"], score=search["score"],
                 mean_forward_m=search["mean_forward_m"], falls=search["falls"],
                 source=dict(command=command, made=datetime.date.today().isoformat(),
                             commit=commit, **search["settings"]),
                 trials=search["trials"],
                 note="the best constant offsets of a grouped coordinate search over rough "
                      "tiles of its own (experiments/learning.py constant_offset_search), "
                      "scored by net forward displacement minus a fall penalty")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(path, json.dumps(prior, indent=2) + "\n")
    return path


def _chunked(base: dict, name: str, episodes: int, chunk: int) -> list[dict]:
    """An arm's episodes as cells of at most `chunk` episodes (finer cells balance the
    workers and lose less to a kill)."""
    return [dict(base, name=f"{name}@{first}", arm=name, first_episode=first,
                 num_episodes=min(chunk, episodes - first))
            for first in range(0, episodes, chunk)]


def _merge_chunks(results: dict) -> dict:
    """{arm: {"episodes": [...]}} from chunked cells, episodes in order."""
    arms = {}
    for row in sorted(results.values(), key=lambda r: r.get("first_episode", 0)):
        arms.setdefault(row.get("arm", row["name"]), []).extend(row["episodes"])
    return {arm: dict(episodes=episodes) for arm, episodes in arms.items()}


def _engine_of(scenario_yaml) -> str:
    """The physics engine of a cell study's scenario text, as its cells load it."""
    return load_scenario(data=scenario_yaml or "{}").physics.engine


def run_feedback_experiment(out="out/experiment_feedback", episodes: int = 50,
                            duration: float = 20.0, workers: int = 2, search_episodes: int = 8,
                            policies=FEEDBACK_POLICIES, root: Path = POLICIES,
                            search_duration: float = 20.0,
                            search_groups=tuple(OFFSET_GROUPS), runs: dict | None = None,
                            chunk: int = 10, scenario_yaml: str | None = None,
                            constant_prior: str | None = None, prior_arms=(),
                            flat_top_arms: dict | None = None) -> dict:
    """Experiment 3 on the shipped policies (see the module docstring): every arm — no
    feedback, the best constant offsets, each shipped policy and each of ``runs`` (name →
    run folder: the runs tried) — on the same ``episodes`` held-out episodes; paired
    differences against the constant and against no feedback with 95 % bootstrap intervals.
    Writes ``feedback.json``, ``feedback_distance.png`` and ``feedback_offsets.png``.
    ``scenario_yaml`` layers over the default scenario in every cell (tests: a small tile).
    ``constant_prior``: the best-constant arm is this stored prior (the kept result of an
    earlier `constant_offset_search`, e.g. ``constant_offsets``) instead of a search run now;
    ``prior_arms``: more constant arms, one per stored prior (``prior_NAME``, under the
    feedback-all task: a prior may set amplitudes and phases too); ``flat_top_arms``: constant
    arms on the trot with flat-topped waveforms, name → (stored prior or None, {joint: k}),
    compared like the prior arms (and every arm against them)."""
    # Deferred: pydrake (not on the robot's computer).
    out = Path(out)
    folders = {name: _policy_folder(name, root) for name in policies}  # refused before work
    folders.update({name: Path(folder) for name, folder in (runs or {}).items()})
    priors = {f"prior_{name}": prior_constant(name) for name in prior_arms}
    shaped = {}
    for name, (prior, flat_top) in (flat_top_arms or {}).items():
        if name in priors or name in ("no_feedback", "constant_offset"):
            raise UserError(f"flat-top arm {name!r} repeats another arm's name")
        priors[name] = (prior_constant(prior) if prior else [0.0] * 45)
        shaped[name] = dict(flat_top)
    search = (stored_search(constant_prior) if constant_prior else
              constant_offset_search(out, search_episodes, search_duration, workers,
                                     search_groups, scenario_yaml))
    base = dict(task="feedback-offset", terrain_seed=EVAL_TERRAIN_SEED, seed=0,
                duration=duration, scenario=scenario_yaml)
    cells = (_chunked(base, "no_feedback", episodes, chunk)
             + _chunked(dict(base, constant=search["action"]), "constant_offset", episodes,
                        chunk))
    for name, action in priors.items():
        cells += _chunked(dict(base, task="feedback-all", constant=action,
                               **({"flat_top": shaped[name]} if name in shaped else {})),
                          name, episodes, chunk)
    tasks, feedback_maps, learners = {}, {}, {}
    for name, folder in folders.items():
        _, info = load_policy_file(folder)
        tasks[name], learners[name] = info["task"], info.get("learner", "ppo")
        policy_task = make_task(info["task"], info["config"])
        # action → F (45: F^x, F^r, F^v) at the policy's own scales, plus its held prior
        feedback_maps[name] = (policy_task.feedback_map(info["config"]),
                               policy_task.held_feedback(info["config"]))
        cells += _chunked(dict(base, task=tasks[name], policy=str(folder),
                               checkpoint=_checkpoint_id(folder)), name, episodes, chunk)
    results = _merge_chunks(_cells_run(cells, out, workers))
    names = ["no_feedback", "constant_offset", *priors, *folders]
    arms = {name: _summary(results[name]["episodes"]) for name in names}
    for name in names[1:]:
        episodes_of = results[name]["episodes"]
        arms[name]["against_no_feedback"] = compare_arms(episodes_of,
                                                         results["no_feedback"]["episodes"])
        if name != "constant_offset":
            arms[name]["against_constant"] = compare_arms(
                episodes_of, results["constant_offset"]["episodes"])
        for prior in priors:  # and against every stored prior run as a constant arm
            if name != prior:
                arms[name][f"against_{prior}"] = compare_arms(
                    episodes_of, results[prior]["episodes"])
        arms[name]["learner"] = learners.get(name, "prior" if name in priors else None)
    offsets, feedback = {}, {}
    engine = _engine_of(scenario_yaml)
    for name in folders:
        mean = np.mean([e["mean_action"] for e in results[name]["episodes"]], axis=0)
        offsets[name] = mean.tolist()
        feedback[name] = (feedback_maps[name][0] @ mean + feedback_maps[name][1]).tolist()
        if name in policies and engine == "drake":
            # (the policies' own evaluation.json is Drake's: a MuJoCo run leaves it alone)
            _write_policy_evaluation(folders[name], tasks[name], "rough",
                                     results[name]["episodes"],
                                     results["no_feedback"]["episodes"], "no feedback")
    report = dict(episodes=episodes, duration_s=duration, engine=engine,
                  arms=arms, constant_search=search,
                  mean_actions=offsets, mean_feedback_rad=feedback, tasks=tasks,
                  runs={name: str(folder) for name, folder in (runs or {}).items()},
                  flat_top_arms={name: dict(prior=(flat_top_arms or {})[name][0], flat_top=ft)
                                 for name, ft in shaped.items()})
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / "feedback.json", json.dumps(report, indent=2) + "\n")
    _plot_feedback(report, results, out)
    return report


def _plot_feedback(report, results, out: Path) -> None:
    # Deferred: matplotlib (slow to load, only plots need it).
    import matplotlib
    matplotlib.use("Agg")
    # Deferred: matplotlib (slow to load, only plots need it).
    import matplotlib.pyplot as plt
    names = list(report["arms"])
    fig, ax = plt.subplots(figsize=(7, 3.5))
    data = [[e["distance_m"] for e in results[n]["episodes"]] for n in names]
    ax.boxplot(data, showmeans=True)
    ax.set_xticks(range(1, len(names) + 1), [n.replace("_", "\n") for n in names])
    ax.set(ylabel="travel distance per episode [m]",
           title=f"rough ground, {report['episodes']} held-out episodes of ≤ "
                 f"{report['duration_s']:.0f} s")
    ax.grid(True, axis="y")
    fig.tight_layout()
    fig.savefig(out / "feedback_distance.png", dpi=100)
    plt.close(fig)
    # Mean F^x (offsets) and F^r (amplitude changes) per oscillator of each policy (its
    # feedback: F^x, F^r, F^v, 15 each), in the panels of the families its task drives.
    families = {}
    for name, mean in report["mean_feedback_rad"].items():
        mean = np.asarray(mean)
        variant = report["tasks"][name].split("-")[1]
        if variant in ("offset", "all"):
            families.setdefault("offset", {})[name] = mean[:15]
        if variant in ("amplitude", "all"):
            families.setdefault("amplitude", {})[name] = mean[15:30]
    families.setdefault("offset", {})["best constant"] = np.asarray(
        report["constant_search"]["offsets_rad"])
    fig, axes = plt.subplots(len(families), 1, figsize=(9, 3.2 * len(families)), sharex=True,
                             squeeze=False)
    x = np.arange(15)
    for ax, family in zip(axes[:, 0], ("offset", "amplitude")):
        bars = families.get(family, {})
        width = 0.8 / max(len(bars), 1)
        for k, (name, values) in enumerate(bars.items()):
            ax.bar(x + k * width, values, width, label=name)
        ax.set(ylabel=f"mean {'F^x, offset' if family == 'offset' else 'F^r, amplitude'} "
                      "[rad]")
        ax.legend(fontsize=8)
        ax.grid(True, axis="y")
    axes[-1, 0].set_xticks(x + 0.4, OSCILLATOR_NAMES, rotation=60, ha="right", fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "feedback_offsets.png", dpi=100)
    plt.close(fig)


# -- experiment 2 ---------------------------------------------------------------------------

def run_spine_experiment(out="out/experiment_spine", speeds: int = 5, episodes_per_speed: int = 2,
                         duration: float = 10.0, workers: int = 2,
                         policies=SPINE_POLICIES, root: Path = POLICIES,
                         scenario_yaml: str | None = None) -> dict:
    """Experiment 2 on the shipped spine policies; writes ``spine.json``, ``spine_speed.png``
    and ``spine_actions.png``."""
    # Deferred: pydrake (not on the robot's computer).
    out = Path(out)
    cells, plan = [], {}
    for name in policies:
        folder = _policy_folder(name, root)
        _, info = load_policy_file(folder)
        task = info["task"]
        low, high = info["config"]["env"]["commands"][task.split("-")[1]]
        commands = np.repeat(np.linspace(low, high, speeds), episodes_per_speed).tolist()
        plan[name] = dict(task=task, commands=commands)
        base = dict(task=task, terrain="flat", terrain_seed=EVAL_TERRAIN_SEED, seed=0,
                    num_episodes=len(commands), duration=duration, commands=commands,
                    scenario=scenario_yaml)
        cells += [dict(base, name=name, policy=str(folder), checkpoint=_checkpoint_id(folder)),
                  dict(base, name=f"{name}_no_spine_motion")]
    results = _cells_run(cells, out, workers)
    report = dict(speeds=speeds, episodes_per_speed=episodes_per_speed, duration_s=duration,
                  engine=_engine_of(scenario_yaml), gaits={})
    for name in policies:
        rows = []
        for arm in (name, f"{name}_no_spine_motion"):
            for e in results[arm]["episodes"]:
                rows.append(dict(arm="policy" if arm == name else "no_spine_motion",
                                 command=e["command"], achieved=e["mean_speed_mps"],
                                 fell=e["fell"], stability=e["stability_value"],
                                 action=e["mean_action"]))
        summary = {}
        for arm in ("policy", "no_spine_motion"):
            r = [x for x in rows if x["arm"] == arm]
            err = np.array([x["achieved"] - x["command"] for x in r])
            slope, slope_se = speed_slope([x["command"] for x in r], [x["achieved"] for x in r])
            summary[arm] = dict(tracking_rmse_mps=float(np.sqrt(np.mean(err ** 2))),
                                speed_slope=slope, speed_slope_se=slope_se,
                                mean_abs_error_mps=float(np.mean(np.abs(err))),
                                mean_speed_mps=float(np.mean([x["achieved"] for x in r])),
                                falls=int(sum(x["fell"] for x in r)),
                                mean_stability_value=float(np.nanmean(
                                    [x["stability"] for x in r])))
        per_speed = []
        for c in sorted({x["command"] for x in rows}):
            r = [x for x in rows if x["command"] == c and x["arm"] == "policy"]
            b = [x for x in rows if x["command"] == c and x["arm"] == "no_spine_motion"]
            action = np.mean([x["action"] for x in r], axis=0)
            per_speed.append(dict(command_mps=c,
                                  achieved_mps=float(np.mean([x["achieved"] for x in r])),
                                  no_spine_motion_mps=float(np.mean([x["achieved"] for x in b])),
                                  spine_action=action.tolist()))
        report["gaits"][name] = dict(summary=summary, per_speed=per_speed, rows=rows)
        if report["engine"] == "drake":  # the policies' own evaluation.json is Drake's
            _write_policy_evaluation(_policy_folder(name, root), plan[name]["task"], "flat",
                                     results[name]["episodes"],
                                     results[f"{name}_no_spine_motion"]["episodes"],
                                     "no spine motion")
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / "spine.json", json.dumps(report, indent=2) + "\n")
    _plot_spine(report, out)
    return report


def _plot_spine(report, out: Path) -> None:
    # Deferred: matplotlib (slow to load, only plots need it).
    import matplotlib
    matplotlib.use("Agg")
    # Deferred: matplotlib (slow to load, only plots need it).
    import matplotlib.pyplot as plt
    names = list(report["gaits"])
    fig, axes = plt.subplots(1, len(names), figsize=(3.2 * len(names), 3.2), squeeze=False)
    for ax, name in zip(axes[0], names):
        per = report["gaits"][name]["per_speed"]
        c = [p["command_mps"] for p in per]
        ax.plot(c, [p["achieved_mps"] for p in per], "o-", label="learned spine")
        ax.plot(c, [p["no_spine_motion_mps"] for p in per], "s--", label="no spine motion")
        ax.plot(c, c, "k:", label="commanded")
        ax.set(title=name.replace("spine_", ""), xlabel="commanded [m/s]")
        ax.grid(True)
    axes[0][0].set(ylabel="achieved forward speed [m/s]")
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "spine_speed.png", dpi=100)
    plt.close(fig)
    labels = [f"{f} {a}" for f in ("offset", "amplitude", "phase")
              for a in ("roll", "pitch", "yaw")]
    fig, axes = plt.subplots(1, len(names), figsize=(3.2 * len(names) + 1.8, 3.4),
                             squeeze=False, sharey=True, constrained_layout=True)
    for ax, name in zip(axes[0], names):
        per = report["gaits"][name]["per_speed"]
        actions = np.array([p["spine_action"] for p in per])
        image = ax.imshow(actions.T, cmap="coolwarm", vmin=-1, vmax=1, aspect="auto")
        ax.set_xticks(range(len(per)), [f"{p['command_mps']:.2f}" for p in per], fontsize=7)
        ax.set(title=name.replace("spine_", ""), xlabel="commanded [m/s]")
    axes[0][0].set_yticks(range(9), labels, fontsize=7)
    fig.colorbar(image, ax=axes[0].tolist(), label="mean action (× scale)")
    fig.savefig(out / "spine_actions.png", dpi=100)
    plt.close(fig)


TRAIN_BUDGET_S = {"feedback": 900.0, "spine": 540.0}  # the shipped policies' wall budgets


def train_policies(names, root: Path, max_wall_s: float, workers: int = 2) -> list[dict]:
    """Trains each named policy afresh from its shipped ``config.yaml`` (its learner, config,
    seed, env count and scenario; a fine-tuned PPO run from the checkpoint it records as
    ``init_from``) into ``root/<name>`` for ``max_wall_s`` each; a killed run resumes."""

    # Deferred: rsl_rl (the optional [rl] extras); pydrake (not on the robot's computer).
    from tqbot_drake.rl.training import CHECKPOINT, train
    done = []
    for name in names:
        config = POLICIES / name / "config.yaml"
        if not config.is_file():
            raise UserError(f"{config} missing: a shipped policy's config is what it re-trains")
        saved = yaml.safe_load(config.read_text())
        folder = Path(root) / name
        checkpoint = STATE_FILE if saved.get("algorithm") == "es" else CHECKPOINT
        resume = (folder / checkpoint).exists()
        # a fine-tuned or warm-started run starts again from the run it started from
        init_from = None if resume else (saved.get("init_from") or {}).get("checkpoint")
        if saved.get("algorithm") == "es":  # the learner it was shipped with
            done.append(train_es(saved["task"], folder, workers=workers, iterations=10 ** 6,
                                 config=None if resume else saved["config"],
                                 seed=saved["seed"], resume=resume, max_wall_s=max_wall_s,
                                 scenario_yaml=None if resume else saved.get("scenario"),
                                 init_from=init_from))
            continue
        done.append(train(saved["task"], folder, envs=saved["envs"], workers=workers,
                          iterations=10 ** 6, config=None if resume else saved["config"],
                          seed=saved["seed"], resume=resume, max_wall_s=max_wall_s,
                          scenario_yaml=None if resume else saved.get("scenario"),
                          init_from=init_from))
    return done


def run_experiment(kind: str, evaluate_only: bool = False, out=None, workers: int = 2,
                   max_wall_s: float | None = None, **kwargs) -> dict:
    """`tqbot experiment feedback|spine`: train (unless ``evaluate_only``), then evaluate."""
    if kind not in ("feedback", "spine"):
        raise UserError(f"unknown experiment {kind!r} (feedback, spine)")
    out = Path(out or f"out/experiment_{kind}")
    names = FEEDBACK_POLICIES if kind == "feedback" else SPINE_POLICIES
    root = POLICIES
    if not evaluate_only:
        root = out / "policies"
        train_policies(names, root, max_wall_s or TRAIN_BUDGET_S[kind], workers)
    run = run_feedback_experiment if kind == "feedback" else run_spine_experiment
    return run(out=out, workers=workers, policies=names, root=root, **kwargs)


__all__ = ["run_experiment", "run_feedback_experiment", "run_spine_experiment",
           "constant_offset_search", "stored_search", "constant_action", "prior_constant",
           "train_policies",
           "run_episodes", "speed_slope", "FEEDBACK_POLICIES", "SPINE_POLICIES"]
