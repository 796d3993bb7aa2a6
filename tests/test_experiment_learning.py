"""`tqbot experiment feedback|spine` on small grids (the full runs are commands: README)."""

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("torch")

ROOT = Path(__file__).resolve().parent.parent
POLICIES = ROOT / "policies"
from conftest import SMALL_TILE  # noqa: E402


def _shipped(names, tmp_path) -> Path:
    """A copy of the named shipped policies (the experiments write each policy's evaluation
    and plots into its folder: the committed ones stay as they are)."""
    import shutil
    missing = [n for n in names if not (POLICIES / n / "policy.pt").is_file()]
    if missing:
        pytest.skip(f"not shipped: {missing}")
    root = tmp_path / "shipped"
    for name in names:
        shutil.copytree(POLICIES / name, root / name)
    return root


def test_feedback_experiment_small_grid(tmp_path):
    from tqbot_drake.experiments.learning import run_feedback_experiment
    root = _shipped(["feedback_offset"], tmp_path)
    report = run_feedback_experiment(tmp_path, episodes=2, duration=1.0, workers=1,
                                     search_episodes=1, search_duration=0.5,
                                     policies=("feedback_offset",), root=root,
                                     search_groups=("front_knees",), scenario_yaml=SMALL_TILE)
    arms = report["arms"]
    assert set(arms) == {"no_feedback", "constant_offset", "feedback_offset"}
    assert all(a["episodes"] == 2 for a in arms.values())
    trials = report["constant_search"]["trials"]
    assert [t["group"] for t in trials] == ["none"] + ["front_knees"] * 4
    # The search keeps what the task rewards: net forward minus a fall penalty, not distance.
    best = max(t["score"] for t in trials)
    assert report["constant_search"]["score"] == pytest.approx(best)
    for t in trials:
        assert t["score"] == pytest.approx(t["mean_forward_m"] - 1.0 * t["falls"] / 1)
    # Every arm is compared with the constant and with no feedback on the same episodes.
    assert set(arms["feedback_offset"]["against_constant"]) >= {"forward_m", "distance_m"}
    assert len(arms["constant_offset"]["against_no_feedback"]["forward_m"]["ci95"]) == 2
    assert len(report["mean_actions"]["feedback_offset"]) == 15
    # The same episodes in every arm: the same starts (tile, heading).
    cells = [json.loads(p.read_text()) for p in (tmp_path / "cells").glob("*@*.json")]
    headings = [[e["heading"] for c in cells if c["arm"] == n for e in c["episodes"]]
                for n in arms]
    assert all(h == headings[0] for h in headings)
    for figure in ("feedback_distance.png", "feedback_offsets.png"):
        assert (tmp_path / figure).stat().st_size > 1000
    # The policy's folder gets the experiment's evaluation, its baseline named.
    evaluation = json.loads((root / "feedback_offset" / "evaluation.json").read_text())
    assert evaluation["baseline_arm"] == "no feedback"
    assert evaluation["comparison"]["forward_m"]["episodes"] == 2
    # A second run reuses every cell (resumable): nothing is re-simulated.
    before = {p: p.stat().st_mtime_ns for p in (tmp_path / "cells").glob("*.json")}
    again = run_feedback_experiment(tmp_path, episodes=2, duration=1.0, workers=1,
                                    search_episodes=1, search_duration=0.5,
                                    policies=("feedback_offset",), root=root,
                                    search_groups=("front_knees",), scenario_yaml=SMALL_TILE)
    assert again["arms"] == report["arms"]
    assert {p: p.stat().st_mtime_ns for p in before} == before


def test_feedback_experiment_with_stored_priors_runs_no_search(tmp_path):
    """--constant-prior: the best-constant arm is the stored prior (no search cells);
    --prior-arm: a prior that sets amplitudes and phases too is an arm of its own, under
    feedback-all, on the same episodes."""
    from tqbot_drake.experiments.learning import run_feedback_experiment, stored_search
    from tqbot_drake.rl.tasks import load_prior
    report = run_feedback_experiment(tmp_path, episodes=2, duration=0.5, workers=1,
                                     policies=(), constant_prior="constant_offsets",
                                     prior_arms=("trot_rough_all",), scenario_yaml=SMALL_TILE,
                                     flat_top_arms={"ft3": (None, {"knee": 3.0})})
    assert list(report["arms"]) == ["no_feedback", "constant_offset", "prior_trot_rough_all",
                                    "ft3"]
    # the flat-topped arm: no feedback on another gait, so it moves unlike the no-feedback arm
    assert report["flat_top_arms"] == {"ft3": {"prior": None, "flat_top": {"knee": 3.0}}}
    assert "against_ft3" in report["arms"]["prior_trot_rough_all"]
    assert report["arms"]["ft3"]["against_no_feedback"]["forward_m"]["mean"] != 0.0
    assert not list((tmp_path / "cells").glob("search_*"))
    stored = load_prior("constant_offsets")
    assert report["constant_search"]["action"] == stored["action"]
    assert report["constant_search"]["settings"]["prior"] == "constant_offsets"
    arm = report["arms"]["prior_trot_rough_all"]
    assert arm["learner"] == "prior" and len(arm["against_constant"]["forward_m"]["ci95"]) == 2
    cells = [json.loads(p.read_text()) for p in (tmp_path / "cells").glob("*@*.json")]
    prior_cell = next(c for c in cells if c["arm"] == "prior_trot_rough_all")
    assert prior_cell["task"] == "feedback-all" and len(prior_cell["constant"]) == 45
    headings = {c["arm"]: [e["heading"] for e in c["episodes"]] for c in cells}
    assert len({tuple(h) for h in headings.values()}) == 1
    from tqbot_drake.rl.tasks import ConfigError
    with pytest.raises(ConfigError, match="does not act on"):
        stored_search("trot_rough_all")  # the constant-offset arm cannot hold amplitudes


def test_feedback_probe_small_grid_keeps_its_best_as_a_feedback_all_prior(tmp_path, command_text):
    from tqbot_drake.errors import UserError
    from tqbot_drake.experiments.feedback_probe import candidate_feedback, run_feedback_probe
    from tqbot_drake.rl.tasks import load_config, load_prior, make_task
    base = load_prior("constant_offsets")["feedback_rad"]
    changed = candidate_feedback(base, {"hips": {"amplitude": -0.15}, "knees": {"phase": 0.5}})
    assert [changed[15 + k] - base[15 + k] for k in range(7, 11)] == [-0.15] * 4
    assert [changed[30 + k] for k in range(11, 15)] == [0.5] * 4
    assert changed[:15] == base[:15]
    # One leg pair (leg order LF, LR, RF, RR within a joint type): front = LF, RF.
    pair = candidate_feedback(base, {"front_knees": {"swing_amplitude": 0.1},
                                     "rear_hips": {"offset": 0.05}})
    assert [pair[60 + k] for k in range(11, 15)] == [0.1, 0.0, 0.1, 0.0]
    assert np.allclose([pair[k] - base[k] for k in range(7, 11)], [0.0, 0.05, 0.0, 0.05])
    with pytest.raises(UserError, match="unknown group 'tail'"):
        candidate_feedback(base, {"tail": {"phase": 0.1}})
    candidates = {"hip_amp-0.15": {"hips": {"amplitude": -0.15}},
                  "knee_phase+pi/4": {"knees": {"phase": 0.785}}}
    report = run_feedback_probe(tmp_path / "probe", candidates=candidates, episodes=2,
                                duration=0.4, workers=1, scenario_yaml=SMALL_TILE,
                                write=tmp_path / "best.json", command="test")
    assert "prior" in command_text("feedback-probe", report)
    trials = {t["name"]: t for t in report["trials"]}
    assert set(trials) == {"prior", *candidates}
    assert trials["prior"]["forward_minus_prior_m"] == 0.0
    assert report["best"] == max(trials.values(), key=lambda t: t["score"])["name"]
    prior = load_prior(str(tmp_path / "best.json"))
    assert prior["source"]["candidate"] == report["best"] and len(prior["trials"]) == 3
    config = load_config(data=f"env: {{prior: {tmp_path / 'best.json'}}}")
    task = make_task("feedback-all", config)
    stored = prior["feedback_rad"]  # 45 (F^x, F^r, F^v) or 75 (with the swing F^x, F^r)
    np.testing.assert_allclose(
        (task.feedback_map(config) @ task.prior_action(config))[:len(stored)], stored,
        atol=1e-12)
    with pytest.raises(UserError, match="beyond the action space"):  # 0.3 rad > the 0.15 scale
        run_feedback_probe(tmp_path / "p2", candidates={"big": {"knees": {"amplitude": 0.3}}},
                           episodes=1, duration=0.2, workers=1, scenario_yaml=SMALL_TILE)


def test_feedback_probe_with_flat_top_knees_walks_another_gait_on_the_same_episodes(tmp_path):
    """--flat-top reaches every arm's gait: the base (here no feedback) moves differently on
    the same episodes, the report and the kept prior record it, and bad values are refused."""
    from tqbot_drake.commands.learning_studies import flat_top_option
    from tqbot_drake.errors import UserError
    from tqbot_drake.experiments.feedback_probe import run_feedback_probe
    from tqbot_drake.rl.tasks import load_prior
    assert flat_top_option(["knee=3", "hip.LF=1.5", "hip.RR=2"]) == {
        "knee": 3.0, "hip": {"LF": 1.5, "RR": 2.0}}
    for bad in ("knee", "knee=high", "elbow=1", "knee=-1", "knee.XX=1"):
        with pytest.raises(UserError):
            flat_top_option([bad])
    candidates = {"knee_amp+0.1": {"knees": {"swing_amplitude": 0.1}}}
    runs = {k: run_feedback_probe(tmp_path / f"k{k}", base="none", candidates=candidates,
                                  episodes=1, duration=1.0, workers=1, scenario_yaml=SMALL_TILE,
                                  flat_top={"knee": k} if k else None,
                                  write=tmp_path / f"k{k}.json", command="test")
            for k in (0, 4)}
    assert runs[0]["flat_top"] == {} and runs[4]["flat_top"] == {"knee": 4}
    moved = [t["forward_m"][0] for r in runs.values() for t in r["trials"] if t["name"] == "prior"]
    assert moved[0] != moved[1]
    assert load_prior(str(tmp_path / "k4.json"))["source"]["flat_top"] == {"knee": 4}


def test_spine_experiment_small_grid(tmp_path):
    from tqbot_drake.experiments.learning import run_spine_experiment
    root = _shipped(["spine_trot"], tmp_path)
    report = run_spine_experiment(tmp_path, speeds=2, episodes_per_speed=1, duration=1.0,
                                  workers=1, policies=("spine_trot",), root=root)
    gait = report["gaits"]["spine_trot"]
    assert set(gait["summary"]) == {"policy", "no_spine_motion"}
    commands = [p["command_mps"] for p in gait["per_speed"]]
    assert commands == sorted(commands) and len(commands) == 2
    assert all(len(p["spine_action"]) == 9 for p in gait["per_speed"])
    assert np.isfinite(gait["summary"]["policy"]["tracking_rmse_mps"])
    assert "speed_slope" in gait["summary"]["policy"]
    assert (tmp_path / "spine_speed.png").is_file()


def test_speed_slope_against_a_hand_case():
    from tqbot_drake.experiments.learning import speed_slope
    slope, se = speed_slope([0.1, 0.2, 0.3, 0.4], [0.05, 0.10, 0.15, 0.20])
    assert slope == pytest.approx(0.5) and se == pytest.approx(0.0, abs=1e-12)
    flat, _ = speed_slope([0.1, 0.2, 0.3], [0.1, 0.1, 0.1])
    assert flat == pytest.approx(0.0, abs=1e-12)


def test_experiment_names_a_missing_policy(tmp_path, capsys):
    from tqbot_drake.errors import UserError
    from tqbot_drake.experiments.learning import run_feedback_experiment
    with pytest.raises(UserError, match="no shipped policy 'feedback_nothing'"):
        run_feedback_experiment(tmp_path, episodes=1, duration=0.2, workers=1,
                                search_episodes=1, search_duration=0.2,
                                policies=("feedback_nothing",), search_groups=())


def test_step_check_and_stall_analysis_small_grids(tmp_path, command_text):
    from tqbot_drake.experiments.stall import neighbour_steps, run_stall_analysis
    from tqbot_drake.experiments.step_check import compare_episodes, run_step_check
    report = run_step_check(tmp_path / "step", {"none": None}, steps=(1 / 1000, 1 / 300),
                            episodes=2, duration=0.3, workers=1, progress=False,
                            base_scenario=SMALL_TILE)
    command_text("step-check", report)
    rows = report["arms"]["none"]
    assert [r["label"] for r in rows["steps"]] == ["1/1000 s", "1/300 s"]
    assert rows["shifted"]["episodes"] == 2 and 0 <= rows["shifted"]["fall_flips"] <= 2
    same = compare_episodes([dict(fell=True, distance_m=1.0, forward_m=0.5)] * 3,
                            [dict(fell=True, distance_m=1.0, forward_m=0.5)] * 3)
    assert same["fall_flips"] == 0 and same["distance_rel_error_median"] == 0
    # A prior that sets hip amplitudes and knee phases too runs as a feedback-all constant.
    from tqbot_drake.experiments.learning import prior_constant
    prior = prior_constant("trot_rough_all")
    stall = run_stall_analysis(tmp_path / "stall", {"none": None, "trot_rough_all": prior},
                               episodes=1, duration=1.0, scenario_yaml=SMALL_TILE)
    assert "trot_rough_all" in command_text("stall-analysis", stall)
    for name in ("none", "trot_rough_all"):
        arm = stall["arms"][name]
        assert arm["swings"] >= 1 and 0 <= arm["swings_with_face_contact"] <= arm["swings"]
    assert (tmp_path / "stall" / "stall.png").is_file()
    # Neighbouring steps of a hand-made tile: |0 - 0.02|, |0.02 - 0.05| and the column pairs.
    steps = neighbour_steps(np.array([[0.0, 0.02], [0.05, 0.05]]))
    assert sorted(np.round(steps, 6)) == [0.0, 0.02, 0.03, 0.05]


def test_spine_action_reaches_every_phase_shift_at_the_default_scale():
    """A negative amplitude is the motion shifted by π, so ±π/2 of phase reaches every
    shift: the action's motion F^r cos(φ + F^v) equals A cos(φ + ψ) for every ψ."""
    import math

    from tqbot_drake.experiments.spine_probe import spine_action
    from tqbot_drake.rl.tasks import load_config
    config = load_config()
    scale = config["env"]["spine_action_scale"]
    phi = np.linspace(0, 2 * np.pi, 50)
    for shift in np.linspace(0, 2 * np.pi, 17)[:-1]:
        a = spine_action(config, {"yaw": (0.087, shift)})
        assert np.all(np.abs(a) <= 1 + 1e-12) and a[3:5] == [0.0, 0.0]
        amplitude, phase = a[5] * scale["amplitude"], a[8] * scale["phase"]
        np.testing.assert_allclose(amplitude * np.cos(phi + phase),
                                   0.087 * np.cos(phi + shift), atol=1e-12)
    with pytest.raises(Exception, match="amplitude"):
        spine_action(config, {"roll": (0.2, 0.0)})
    config["env"]["spine_action_scale"]["phase"] = 0.5
    with pytest.raises(Exception, match="phase scale"):
        spine_action(config, {"roll": (0.05, math.pi / 2)})


def test_spine_probe_small_grid(tmp_path, command_text):
    from tqbot_drake.experiments.spine_probe import run_spine_probe
    report = run_spine_probe(tmp_path, "spine-trot", ("roll", "yaw"), 5.0, phases=2,
                             episodes=1, duration=0.5, curve=(0.5,), workers=1)
    command_text("spine-probe", report)
    assert report["grid_cells"] == 4 and len(report["curve"]) == 1
    speeds = [r["mean_speed_mps"] for r in report["rows"] if r["kind"] == "grid"]
    assert report["fastest"]["mean_speed_mps"] == max(speeds)
    assert len(set(np.round(speeds, 6))) > 1  # the spine motion changes the speed
    assert (tmp_path / "probe.csv").is_file() and Path(report["figure"]).is_file()
    # Resumable: a second run computes nothing and reports the same.
    again = run_spine_probe(tmp_path, "spine-trot", ("roll", "yaw"), 5.0, phases=2,
                            episodes=1, duration=0.5, curve=(0.5,), workers=1)
    assert again["rows"] == report["rows"]


def test_evaluation_reports_how_each_arm_followed_its_speed_command():
    # Drake-free: the tracking summary of `tqbot evaluate` for a spine task's episodes
    from tqbot_drake.rl.evaluate import tracking

    def episode(command, speed):
        return dict(command=command, mean_speed_mps=speed)

    followed = tracking([episode(0.1, 0.11), episode(0.2, 0.19), episode(0.3, 0.31)])
    assert followed["rmse_mps"] == pytest.approx(0.01)
    assert followed["mean_abs_error_mps"] == pytest.approx(0.01)
    assert followed["speed_slope"] == pytest.approx(1.0)
    ignored = tracking([episode(0.1, 0.2), episode(0.2, 0.2), episode(0.3, 0.2)])
    assert ignored["speed_slope"] == pytest.approx(0.0, abs=1e-12)
    assert ignored["rmse_mps"] == pytest.approx(np.sqrt(0.02 / 3))
    # a feedback task's episodes carry no command: no tracking
    assert tracking([dict(command=None, mean_speed_mps=0.1)]) is None


def test_seam_check_small_grid_and_bad_input(tmp_path, command_text):
    """`tqbot seam-check`: the trot on a flat tile of flush blocks, one cell per (solver, arm,
    blocks); the one-block cell is the reference of its solver's ratios; bad input refused."""
    from tqbot_drake.errors import UserError
    from tqbot_drake.experiments.seam_check import run_seam_check, seam_cells
    report = run_seam_check(tmp_path / "seam", blocks=(48,), approximations=("lagged",),
                            mujoco=False, duration=0.6, workers=1, progress=False)
    rows = {r["blocks"]: r for r in report["rows"]}
    assert set(rows) == {0, 48} and rows[0]["forward_over_flat"] == 1.0
    assert rows[48]["forward_over_flat"] is not None and rows[48]["net_forward_m"] != \
        rows[0]["net_forward_m"]  # another floor: the same start, another trajectory
    assert "48 blocks" in command_text("seam-check", report)
    with pytest.raises(UserError, match="whole numbers"):
        seam_cells(blocks=(2.5,))
    with pytest.raises(UserError, match="TAMSI"):
        seam_cells(approximations=("tamsi",))
    with pytest.raises(UserError, match="tile size"):
        seam_cells(tile_size=150.0)
    assert seam_cells(blocks=(3,), tile_size=36.0, mujoco=False)[-1]["key"].endswith("_36m")
