import numpy as np
import pytest
import yaml
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from tqbot_drake.cpg import (
    GAITS_DIR,
    HIPS,
    KNEES,
    SHOULDERS,
    TOPOLOGIES,
    CpgNetwork,
    Gait,
    GaitError,
    blend,
    gait_from_dict,
    gait_names,
    load_gait,
    order_parameter,
    setpoints,
    stance_weight,
    topology_matrix,
)
from tqbot_drake.experiments.cpg_topologies import analyse, run_cpg


def test_library_has_every_gait_and_they_validate():
    assert {"walk", "trot", "pace", "bound", "trot_in_place", "backward_trot", "sideways_left",
            "sideways_right", "turning_left", "turning_right"} <= set(gait_names())
    for name in gait_names():
        gait = load_gait(name)
        assert np.all(gait.frequency_stance > 0) and np.all(np.isfinite(gait.as_vector()))
    # Reference frequency = leg cycle frequency: 1 / (0.5/0.4 + 0.5/1.6) for the walk.
    assert load_gait("walk").cycle_frequency == pytest.approx(1 / 1.5625)
    assert load_gait("pace").cycle_frequency == pytest.approx(1.3)
    assert load_gait("turning_left").offset[3] < 0 < load_gait("turning_right").offset[3]


@pytest.mark.parametrize("mutation, words", [
    (lambda d: d.pop("frequency"), "missing field frequency"),
    (lambda d: d["frequency"].update(stance=-1.0), "frequency.stance and frequency.swing"),
    (lambda d: d["amplitude"]["swing"].update(elbow=1.0), r"amplitude.swing.elbow"),
    (lambda d: d.update(phase_lags_pi=[0.0] * 14), "phase_lags_pi must list 15"),
    (lambda d: d["amplitude"]["stance"].update(hip="big"), r"amplitude.stance.hip"),
    (lambda d: d.update(colour="red"), "unknown field"),
])
def test_malformed_gaits_are_refused_naming_the_field(mutation, words):
    import yaml

    from tqbot_drake.cpg import GAITS_DIR
    data = yaml.safe_load((GAITS_DIR / "trot.yaml").read_text())
    mutation(data)
    with pytest.raises(GaitError, match=f"gait trot: .*{words}"):
        gait_from_dict(data)


def test_topologies_are_explicit_and_divergent_2_is_a_tree():
    for name in TOPOLOGIES:
        a = topology_matrix(name)
        assert a[0].sum() == 0 and a[1, 0] == 1 and a[:, 0].sum() == 1
    tree = topology_matrix("divergent_2")
    assert np.all(tree.sum(axis=1)[1:] == 1)  # every output oscillator has exactly one driver
    assert np.all(tree * tree.T == 0)  # nothing flows back
    assert topology_matrix("divergent_1")[HIPS[0], HIPS[1]] == 0  # no coupling between legs
    assert topology_matrix("adjacent_1")[HIPS[0], HIPS[1]] == 1
    with pytest.raises(ValueError, match="unknown CPG topology"):
        topology_matrix("ring")


def test_stance_weight_is_one_exactly_while_theta_prime_falls():
    phi = np.linspace(0, 2 * np.pi, 1001)[:-1]
    lam = stance_weight(phi, 1.0, 0.0)
    falling = np.sin(phi) > 0  # θ' = cos φ falling
    np.testing.assert_array_equal(lam[falling], 1.0)
    np.testing.assert_array_equal(lam[np.sin(phi) < 0], 0.0)
    # θ̇' = 0 cases: at φ = 0 θ' is at its maximum (θ̈' < 0) → stance; at φ = π → swing.
    assert stance_weight(0.0, 1.0, 0.0) == 1.0
    assert stance_weight(np.pi - 1e-9, 1.0, 0.0) == 1.0
    assert stance_weight(np.pi + 1e-9, 1.0, 0.0) == 0.0
    assert stance_weight(0.0, 0.0, 0.0) == 1.0  # θ̇' = θ̈' = 0
    assert blend(1.0, 2.0, 5.0) == 2.0 and blend(0.0, 2.0, 5.0) == 5.0


def run_alone(gait, end, topology="divergent_2", phases=None):
    return run_cpg([(0.0, gait)], topology, end, initial_phases=phases)


def test_uncoupled_oscillator_advances_at_two_pi_f_and_amplitudes_converge_exponentially():
    gait = load_gait("trot")
    builder = DiagramBuilder()
    from tqbot_drake.cpg import add_cpg
    cpg, _, _ = add_cpg(builder, [(0.0, gait)])
    simulator = Simulator(builder.Build())
    context = cpg.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    x = context.get_discrete_state(0).value().copy()
    x[16:48] = 0.0  # amplitudes from zero
    x[48:64] = 0.0  # offsets from zero
    context.SetDiscreteState(0, x)
    simulator.AdvanceTo(0.3)
    after = cpg.GetMyContextFromRoot(simulator.get_context()).get_discrete_state(0).value()
    ticks = 90  # updates at t = 0, 1/300, ..., 89/300 (the one at 0.3 s is not yet applied)
    expected = gait.amplitude_swing * (1 - np.exp(-20 * ticks / 300))
    np.testing.assert_allclose(after[32:48], expected, atol=1e-12)
    expected_x = gait.offset * (1 - np.exp(-20 * ticks / 300))
    np.testing.assert_allclose(after[48:64], expected_x, atol=1e-12)
    # The reference (never driven) advances at exactly 2π f.
    assert after[0] == pytest.approx((gait.phase_lag[0] + 2 * np.pi * 1.0 * ticks / 300)
                                     % (2 * np.pi), abs=1e-12)


def test_two_coupled_oscillators_lock_to_the_commanded_lag_from_any_phase():
    rng = np.random.default_rng(0)
    gait = load_gait("trot")
    for _ in range(3):
        run = run_alone(gait, 5.0, phases=rng.uniform(0, 2 * np.pi, 16))
        final = run["phases"][-1]
        lag_error = np.angle(np.exp(1j * ((final[1] - final[0]) - (gait.phase_lag[1]
                                                                   - gait.phase_lag[0]))))
        assert abs(lag_error) < 1e-3


@pytest.mark.parametrize("name", ["trot", "pace", "bound", "trot_in_place"])
def test_gaits_lock_under_divergent_2_from_random_phases(name):
    gait = load_gait(name)
    run = run_alone(gait, 5.0, phases=np.random.default_rng(1).uniform(0, 2 * np.pi, 16))
    assert run["h"][-1] > 0.99
    phases = run["phases"][-1]
    hip = phases[HIPS]
    same = {"trot": [(0, 3), (1, 2)], "pace": [(0, 1), (2, 3)], "bound": [(0, 2), (1, 3)],
            "trot_in_place": [(0, 3), (1, 2)]}[name]
    for a, b in same:
        assert abs(np.angle(np.exp(1j * (hip[a] - hip[b])))) < 1e-2


def test_walk_swing_order_is_lr_lf_rr_rf():
    run = run_alone(load_gait("walk"), 6.0, topology="divergent_1")
    t, stance = run["time"], run["stance"]
    late = t > 3.0
    starts = []
    for leg in range(4):
        onsets = np.flatnonzero(np.diff(stance[late, leg]) < 0)  # stance → swing
        starts.append(t[late][onsets[0] + 1])
    order = [("LF", "LR", "RF", "RR")[i] for i in np.argsort(starts)]
    rotations = [order[i:] + order[:i] for i in range(4)]
    assert ["LR", "LF", "RR", "RF"] in rotations


def test_feedback_shapes_the_output_only():
    rng = np.random.default_rng(2)
    phase, r_st, r_sw, x = (rng.normal(size=16) for _ in range(4))
    lam = rng.integers(0, 2, 16).astype(float)
    zero = setpoints(phase, r_st, r_sw, x, lam, np.zeros(45))
    fx = rng.normal(size=15)
    np.testing.assert_allclose(setpoints(phase, r_st, r_sw, x, lam,
                                         np.concatenate([fx, np.zeros(30)])) - zero, fx)
    fv = rng.normal(size=15)
    shifted = setpoints(phase, r_st, r_sw, x, lam, np.concatenate([np.zeros(30), fv]))
    moved = phase.copy()
    moved[1:] += fv
    np.testing.assert_allclose(shifted, setpoints(moved, r_st, r_sw, x, lam, np.zeros(45)))


def test_unconnected_feedback_equals_zero_feedback():
    gait = load_gait("trot")
    cpg = CpgNetwork(initial_gait=gait)
    context = cpg.CreateDefaultContext()
    cpg.GetInputPort("gait").FixValue(context, gait.as_vector())
    cpg.GetInputPort("stance_weight").FixValue(context, [1, 0, 1, 0])
    free = cpg.GetOutputPort("setpoints").Eval(context).copy()
    cpg.GetInputPort("feedback").FixValue(context, np.zeros(45))
    np.testing.assert_array_equal(cpg.GetOutputPort("setpoints").Eval(context), free)


def test_trot_in_place_hip_trajectory_shape():
    # μ = π/2: stance is the half cycle where the hip angle sits near its offset's front half
    # (cos φ > 0): the foot steps up and down rather than sweeping.
    gait = load_gait("trot_in_place")
    phi = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    lam = stance_weight(phi, 1.0, gait.stance_phase_offset[0])
    away = np.abs(np.cos(phi)) > 1e-9  # the two switch instants themselves are ties
    np.testing.assert_array_equal(lam[away], (np.cos(phi) > 0)[away])
    hip = blend(lam, gait.amplitude_stance[HIPS[0]], gait.amplitude_swing[HIPS[0]]) * np.cos(phi)
    assert np.all(hip[lam == 1] == 0) and np.all(hip[lam == 0] <= 1e-12)


def test_gait_switches_keep_setpoints_continuous_and_report_lock():
    from tqbot_drake.experiments.cpg_topologies import SEQUENCE
    schedule = [(start, load_gait(name)) for name, start in SEQUENCE]
    run = run_cpg(schedule, "divergent_2", 23.0,
                  initial_phases=np.random.default_rng(0).uniform(0, 2 * np.pi, 16))
    step = np.abs(np.diff(run["setpoints"], axis=0)).max()
    # Documented bound per 300 Hz tick: offsets and amplitudes move at most a·ΔX·dt
    # (20·0.44/300 ≈ 0.03), phases at most R·φ̇·dt (0.52·22/300 ≈ 0.04), and an unlocked
    # stance/swing switch can add |R_st − R_sw|·|cos φ| ≤ 0.52: 0.6 rad.
    assert step < 0.6
    segments = analyse(run)
    by_gait = {s["gait"]: s for s in segments}
    for name in ("trot", "pace", "bound"):
        assert by_gait[name]["time_to_lock_s"] is not None
        assert by_gait[name]["mean_h_last_2s"] > 0.99
    assert set(by_gait["walk"]["stance_swing_ratio"]) == {"LF", "LR", "RF", "RR"}
    assert by_gait["walk"]["intrinsic_stance_swing_ratio"] == pytest.approx(4.0)


def test_order_parameter_is_one_at_lock():
    gait = load_gait("bound")
    h, _ = order_parameter(gait.phase_lag + 0.7, gait.phase_lag)
    assert h == pytest.approx(1.0)
    assert SHOULDERS[0] == 4 and KNEES[-1] == 15


def test_compiled_kernels_agree_with_the_pure_functions():
    from tqbot_drake import cpg
    rng = np.random.default_rng(3)
    gait = cpg.load_gait("walk")
    vector = gait.as_vector()
    network = cpg.CpgNetwork("divergent_1", 300.0, gait)
    x = np.concatenate([rng.uniform(0, 2 * np.pi, 16), rng.uniform(0, 0.5, 48),
                        rng.uniform(5, 8, 16)])
    lam4 = np.array([1.0, 0.0, 1.0, 0.0])
    lam16 = cpg.expand_leg_weights(lam4)
    new = x.copy()
    cpg._update_kernel(new, vector, lam4, network._edges, network._params)
    src, dst = network._edges
    weights = network._params[:src.size]
    rate = cpg.phase_rate(x[:16], lam16, vector, src, dst, weights)
    np.testing.assert_allclose(new[64:], rate, atol=1e-12)
    np.testing.assert_allclose(new[:16], (x[:16] + network._dt * rate) % (2 * np.pi), atol=1e-12)
    np.testing.assert_allclose(new[16:32], vector[:16] + (x[16:32] - vector[:16])
                               * np.exp(-cpg.AMPLITUDE_RATE / 300.0), atol=1e-12)
    feedback = rng.normal(size=45) * 0.1
    swing = rng.normal(size=30) * 0.1
    out = np.empty(15)
    cpg._setpoints_kernel(x, lam4, feedback, swing, vector, out)
    np.testing.assert_allclose(out, cpg.setpoints(x[:16], x[16:32], x[32:48], x[48:64], lam16,
                                                  feedback, swing), atol=1e-12)
    # Flat-topped waveforms: the kernel reads each oscillator's sharpness from the gait vector.
    shaped_gait = gait.with_flat_top({"knee": 3.0, "hip": {"LF": 1.5}})
    shaped = np.empty(15)
    cpg._setpoints_kernel(x, lam4, feedback, swing, shaped_gait.as_vector(), shaped)
    np.testing.assert_allclose(shaped, cpg.setpoints(x[:16], x[16:32], x[32:48], x[48:64], lam16,
                                                     feedback, swing, shaped_gait.flat_top),
                               atol=1e-12)
    changed = set((np.flatnonzero(np.abs(shaped - out) > 1e-9) + 1).tolist())
    assert changed == {*cpg.KNEES.tolist(), int(cpg.HIPS[0])}
    # Swing feedback acts on the legs in swing (λ = 0: legs 1 and 3) and nowhere else.
    without = np.empty(15)
    cpg._setpoints_kernel(x, lam4, feedback, np.zeros(30), vector, without)
    moved = np.flatnonzero(np.abs(out - without) > 1e-12) + 1  # oscillator numbers
    legs = {int(cpg.OSCILLATOR_LEG[k]) for k in moved}
    assert legs == {1, 3}
    phases, rates, mu = rng.uniform(0, 2 * np.pi, 4), rng.uniform(-3, 8, 4), rng.uniform(0, 3, 4)
    phases[0], mu[0] = 0.0, 0.0  # θ̇' = 0 case
    weight = np.empty(4)
    all_phases = np.zeros(16)
    all_phases[cpg.HIPS] = phases
    cpg._stance_weight_kernel(all_phases, rates, mu, weight)
    np.testing.assert_array_equal(weight, cpg.stance_weight(phases, rates, mu))


def test_cpg_topologies_text_output(command_text, tmp_path):
    """`tqbot cpg-topologies --locking-analysis` without --json, on a two-topology study."""
    from tqbot_drake.experiments.cpg_topologies import locking_analysis, run_topology_study
    report = dict(sequence=run_topology_study(topologies=("divergent_2",), end_time=4.0,
                                              sequence=(("trot", 0.0),)),
                  locking_analysis=locking_analysis(topologies=("divergent_2",)))
    text = command_text("cpg-topologies", report, "--locking-analysis", "--out", str(tmp_path))
    assert "divergent_2" in text and "lock" in text


def test_why_more_coupling_locks_slower():
    """The patterns are equilibria when stance and swing frequencies are equal (h stays 1 from
    the pattern) and not with the walk's unequal ones; the locking rate is the grounded
    Laplacian's slowest eigenvalue: w/15.9 where roll is coupled back to the group (full),
    w for the directed tree, and it scales with w."""
    from tqbot_drake.experiments.cpg_topologies import (
        locking_analysis,
        measured_locking_rate,
        predicted_locking_rate,
    )
    analysis = locking_analysis(topologies=("full", "divergent_2"))
    for topology, entry in analysis.items():
        assert entry["from_pattern"]["trot"]["equal_frequencies"]
        assert entry["from_pattern"]["trot"]["min_h"] > 1 - 1e-9
        assert not entry["from_pattern"]["walk"]["equal_frequencies"]
        assert entry["from_pattern"]["walk"]["min_h"] < 0.95
    full = analysis["full"]["rates"][0]
    assert full["predicted_rate"] == pytest.approx(0.251, abs=1e-3)
    assert full["measured_rate"] == pytest.approx(full["predicted_rate"], rel=0.02)
    tree = analysis["divergent_2"]["rates"][0]
    assert tree["predicted_rate"] == pytest.approx(4.0)
    assert tree["measured_rate"] > 5 * full["measured_rate"]
    assert predicted_locking_rate("full", 8.0) == pytest.approx(
        2 * predicted_locking_rate("full", 4.0))
    assert measured_locking_rate("full", 8.0) == pytest.approx(
        2 * full["measured_rate"], rel=0.02)


def test_flat_top_waveform_keeps_peaks_and_zeros_and_holds_the_knee_up_longer():
    """s_k(c) = tanh(k c)/tanh(k): the cosine at k = 0, the same peaks and zeros at any k, odd,
    monotone; on a knee's swing (the half cosine sin ψ, ψ ∈ [0, π] from lift-off) it spends far
    longer near its top than the cosine does."""
    from tqbot_drake.cpg import flat_top_wave
    c = np.linspace(-1, 1, 201)
    np.testing.assert_allclose(flat_top_wave(c, 0.0), c)
    for k in (0.5, 3.0, 8.0):
        s = flat_top_wave(c, k)
        assert s[0] == pytest.approx(-1) and s[-1] == pytest.approx(1)
        assert s[100] == pytest.approx(0, abs=1e-15)
        np.testing.assert_allclose(s, -s[::-1], atol=1e-15)
        assert np.all(np.diff(s) > 0)
    np.testing.assert_allclose(flat_top_wave(c, 1e-7), c, atol=1e-9)  # continuous at k = 0
    psi = np.linspace(0, np.pi, 1001)
    above = {k: np.mean(flat_top_wave(np.sin(psi), k) >= 0.8) for k in (0.0, 3.0)}
    assert above[0.0] == pytest.approx(0.41, abs=0.01) and above[3.0] == pytest.approx(0.76,
                                                                                      abs=0.01)
    # a tenth of the way into the swing: 31 % of the lift with the cosine, 73 % at k = 3
    assert flat_top_wave(np.sin(0.1 * np.pi), 3.0) == pytest.approx(0.733, abs=0.001)


def test_flat_top_in_gait_files_is_checked_and_with_flat_top_touches_only_its_joints():
    from tqbot_drake.cpg import GaitError, gait_from_dict
    data = yaml.safe_load((GAITS_DIR / "trot.yaml").read_text())
    assert np.all(gait_from_dict(data).flat_top == 0)
    data["flat_top"] = {"knee": {"LF": 2.0, "RR": 4.0}}
    gait = gait_from_dict(data)
    assert gait.flat_top[KNEES].tolist() == [2.0, 0.0, 0.0, 4.0]
    assert gait.as_vector().shape == (Gait.VECTOR_SIZE,) == (112,)
    for bad, words in (({"knee": -1.0}, "≥ 0"), ({"elbow": 1.0}, "flat_top.elbow"),
                       ({"knee": "high"}, "finite number")):
        data["flat_top"] = bad
        with pytest.raises(GaitError, match=words):
            gait_from_dict(data)
    shaped = load_gait("trot").with_flat_top({"knee": {"LR": 3.0}})
    assert shaped.flat_top.tolist() == [0.0] * 13 + [3.0, 0.0, 0.0]
    again = shaped.with_flat_top({"hip": 1.0})
    assert again.flat_top[KNEES].tolist() == [0.0, 3.0, 0.0, 0.0]
    assert again.flat_top[HIPS].tolist() == [1.0] * 4
    with pytest.raises(GaitError, match="≥ 0"):
        shaped.with_flat_top({"knee": -0.5})
