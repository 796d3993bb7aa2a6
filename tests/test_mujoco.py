"""MuJoCo's TQbot against Drake's, built from the same source: the same bodies, joints, limits,
geometry and cables, the same dynamics at a state, the same standing robot. Each check states
its tolerance; the figures are those of one model, so most agree to rounding."""

import copy

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from pydrake.multibody.plant import MultibodyPlant  # noqa: E402

from tqbot_drake.cables import CableForces, spine_cables  # noqa: E402
from tqbot_drake.model import (  # noqa: E402
    ACTUATED_JOINTS,
    LEG_NAMES,
    MODEL_NAME,
    SPINE_JOINTS,
    add_tqbot,
)
from tqbot_drake.mujoco_model import MujocoStepper, make_mujoco_robot  # noqa: E402
from tqbot_drake.scenario import load_scenario  # noqa: E402

CONFIGS = [1, 2]


def _drake(scenario, time_step=0.0):
    plant = MultibodyPlant(time_step)
    instance = add_tqbot(plant, scenario)
    plant.Finalize()
    return plant, instance


@pytest.fixture(scope="module", params=CONFIGS)
def pair(request):
    scenario = load_scenario(data=f"robot: {{spine: {{configuration: {request.param}}}}}")
    plant, instance = _drake(scenario)
    return scenario, make_mujoco_robot(scenario), plant, instance


def _name(model, kind, index):
    return mujoco.mj_id2name(model, kind, index)


def test_masses_and_inertias_are_drakes(pair):
    """Every body's mass, centre of mass and rotational inertia (about its centre of mass, in
    its frame): equal to 1e-9."""
    _, robot, plant, instance = pair
    m = robot.model
    context = plant.CreateDefaultContext()
    for b in range(1, m.nbody):
        body = plant.GetBodyByName(_name(m, mujoco.mjtObj.mjOBJ_BODY, b), instance)
        spatial = body.CalcSpatialInertiaInBodyFrame(context)
        assert m.body_mass[b] == pytest.approx(spatial.get_mass(), abs=1e-9)
        np.testing.assert_allclose(m.body_ipos[b], spatial.get_com(), atol=1e-9)
        I_com = spatial.Shift(spatial.get_com()).CalcRotationalInertia().CopyToFullMatrix3()
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, m.body_iquat[b])
        R = R.reshape(3, 3)
        np.testing.assert_allclose(R @ np.diag(m.body_inertia[b]) @ R.T, I_com, atol=1e-9)
    assert m.body_mass.sum() == pytest.approx(plant.CalcTotalMass(context), abs=1e-9)


def test_joints_limits_damping_springs_and_armature_are_drakes(pair):
    scenario, robot, plant, instance = pair
    m = robot.model
    assert {_name(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(m.njnt)} - {"middle_free"} \
        == set(robot.joint_names)
    a = scenario.actuators
    for name in robot.joint_names:
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
        joint = plant.GetJointByName(name, instance)
        dof = m.jnt_dofadr[j]
        assert m.dof_damping[dof] == pytest.approx(joint.default_damping(), abs=1e-12)
        if name.startswith("winch"):
            assert not m.jnt_limited[j]
        else:
            np.testing.assert_allclose(m.jnt_range[j], [joint.position_lower_limits()[0],
                                                        joint.position_upper_limits()[0]],
                                       atol=1e-6)  # the URDF's 6 significant digits
        expected = a.rotor_inertia * a.gear_ratio ** 2 if name in ACTUATED_JOINTS else 0.0
        assert m.dof_armature[dof] == pytest.approx(expected, abs=1e-12)
    variant = scenario.robot.spine.variant()
    for name in SPINE_JOINTS:
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
        axis = name.rsplit("_", 1)[1]
        assert m.jnt_stiffness[j] == pytest.approx(getattr(variant, f"stiffness_{axis}"))
    # The Drake layout round trip (q and v, the floating base's frames included).
    rng = np.random.default_rng(0)
    x = rng.standard_normal(robot.nq_drake + robot.nv_drake)
    q0 = robot.base_q_drake
    x[q0:q0 + 4] /= np.linalg.norm(x[q0:q0 + 4])
    data = mujoco.MjData(m)
    robot.set_drake_state(data, x)
    np.testing.assert_allclose(robot.drake_state(data.qpos, data.qvel), x, atol=1e-12)


def _standing(scenario, robot, plant, instance):
    context = plant.CreateDefaultContext()
    x = robot.standing_state(xy=(0.3, -0.2), heading=0.4)
    plant.SetPositionsAndVelocities(context, instance, x)
    data = mujoco.MjData(robot.model)
    robot.set_drake_state(data, x)
    mujoco.mj_forward(robot.model, data)
    return context, data


def test_feet_and_wire_anchors_stand_where_drakes_do(pair):
    """In the standing pose (moved and turned), every body's pose and every wire end's two
    anchors: equal to 1e-9 m."""
    scenario, robot, plant, instance = pair
    context, data = _standing(scenario, robot, plant, instance)
    m = robot.model
    for b in range(1, m.nbody):
        body = plant.GetBodyByName(_name(m, mujoco.mjtObj.mjOBJ_BODY, b), instance)
        X = body.EvalPoseInWorld(context)
        np.testing.assert_allclose(data.xpos[b], X.translation(), atol=1e-9)
        np.testing.assert_allclose(data.xmat[b].reshape(3, 3), X.rotation().matrix(),
                                   atol=1e-9)
    for cable in spine_cables(scenario):
        for end, body, point in (("a", cable.body_a, cable.p_AP), ("b", cable.body_b,
                                                                   cable.p_BQ)):
            site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"{cable.name}_{end}")
            p_W = plant.GetBodyByName(body, instance).EvalPoseInWorld(context).multiply(point)
            np.testing.assert_allclose(data.site_xpos[site], p_W, atol=1e-9)
    feet = np.array([data.xpos[b] for b in robot.foot_bodies])
    assert np.allclose(feet[:, 2], scenario.robot.leg.foot_radius, atol=1e-9)


def test_wire_lengths_and_moment_arms_across_the_spines_range(pair):
    """At 20 random spine postures within ±20° on each of the six spine joints: each wire end's
    length (MuJoCo's tendon against Drake's `CableForces`) to 1e-9 m, and its moment arms
    dℓ/dq on the spine joints (MuJoCo's analytic tendon Jacobian against a central difference
    of Drake's lengths, step 1e-6 rad) to 1e-6 m."""
    scenario, robot, plant, instance = pair
    forces = CableForces(plant, spine_cables(scenario), 1e-3,
                         model_instance=instance)
    fc = forces.CreateDefaultContext()
    data = mujoco.MjData(robot.model)
    rng = np.random.default_rng(1)
    index = dict(zip(robot.joint_names, robot.joint_q_drake))
    base = robot.standing_state()
    nq = robot.nq_drake

    def drake_lengths(x):
        forces.GetInputPort("state").FixValue(fc, x)
        return forces.GetOutputPort("lengths").Eval(fc).copy()
    for _ in range(20):
        x = base.copy()
        for name in SPINE_JOINTS:
            x[index[name]] = rng.uniform(-np.radians(20), np.radians(20))
        robot.set_drake_state(data, x)
        mujoco.mj_forward(robot.model, data)
        lengths = drake_lengths(x)
        np.testing.assert_allclose(data.ten_length[robot.cable_tendons], lengths, atol=1e-9)
        jacobian = _tendon_jacobian(robot.model, data)
        for name in SPINE_JOINTS:
            dof = robot.model.jnt_dofadr[mujoco.mj_name2id(robot.model,
                                                           mujoco.mjtObj.mjOBJ_JOINT, name)]
            plus, minus = x.copy(), x.copy()
            plus[index[name]] += 1e-6
            minus[index[name]] -= 1e-6
            arm = (drake_lengths(plus) - drake_lengths(minus)) / 2e-6
            np.testing.assert_allclose(jacobian[robot.cable_tendons, dof], arm, atol=1e-6)
    assert nq == plant.num_positions()


def _tendon_jacobian(model, data):
    """The tendons' Jacobian (ntendon × nv), dense (MuJoCo stores it sparse)."""
    if data.ten_J.ndim == 2:
        return np.array(data.ten_J)
    dense = np.zeros((model.ntendon, model.nv))
    mujoco.mju_sparse2dense(dense, data.ten_J, model.ten_J_rownnz, model.ten_J_rowadr,
                            model.ten_J_colind)
    return dense


def test_free_floating_accelerations_are_drakes(pair):
    """A random state in the air (moving joints, a spinning, tumbling base, bent springs; no
    contact, no motor torque, slack wires): the accelerations of every joint and of the base
    agree with Drake's continuous forward dynamics to 1e-6 (relative to their size). Then
    free fall at rest: g everywhere."""
    scenario, robot, plant, instance = pair
    rng = np.random.default_rng(2)
    index = dict(zip(robot.joint_names, robot.joint_q_drake))
    x = robot.standing_state()
    for name in robot.joint_names:
        if not name.startswith("winch"):
            x[index[name]] += rng.uniform(-0.2, 0.2)
    x[robot.base_q_drake + 6] = 2.0  # in the air
    x[robot.nq_drake:] = rng.uniform(-1.0, 1.0, robot.nv_drake)
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, instance, x)
    vdot_drake = plant.EvalTimeDerivatives(context).get_vector().CopyToVector()[
        robot.nq_drake:]
    model = copy.deepcopy(robot.model)  # no motor at all (a PD actuator pulls even at ctrl 0)
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_ACTUATION
    data = mujoco.MjData(model)
    robot.set_drake_state(data, x)
    mujoco.mj_forward(model, data)
    # qacc in Drake's v layout: the same map as velocities (angular in the body frame there).
    acceleration = robot.drake_state(np.asarray(data.qpos), np.asarray(data.qacc))[
        robot.nq_drake:]
    # The base's angular term: ω̇_W = R ω̇_B (ω_W × ω_W = 0), which drake_state applies.
    scale = np.abs(vdot_drake).max()
    np.testing.assert_allclose(acceleration, vdot_drake, atol=1e-6 * scale)
    data = mujoco.MjData(model)
    x = robot.standing_state()
    x[robot.base_q_drake + 6] = 2.0
    robot.set_drake_state(data, x)
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.qacc[robot.base_dof:robot.base_dof + 3], [0, 0, -9.81],
                               atol=1e-9)
    np.testing.assert_allclose(np.delete(data.qacc, np.s_[robot.base_dof:robot.base_dof + 3]),
                               0.0, atol=1e-9)


@pytest.mark.parametrize("driver", ["builtin_pd", "a1"])
def test_standing_height_and_motor_torques_match_drakes_station(driver):
    """2 s standing on flat ground, holding the standing command, on either driver: the
    middle segment's height within 0.5 mm of Drake's station; the knees' torques (11–12.5
    N·m, carrying the weight) within 0.3 N·m, the hips' within 0.5 N·m, the winches' within
    3 %, the wires' tensions within 2 %. The shoulders' (about 5–6 N·m) only within 1.5 N·m:
    they carry the feet's sideways friction, which a robot standing on four feet leaves
    statically indeterminate — each engine's contact compliance and friction regularisation
    settles it its own way (measured: 4.9 against 5.9 N·m). Contact is soft in both engines
    and fitted, not derived (docs/engines.md)."""
    from pydrake.systems.analysis import Simulator

    from tqbot_drake.station import get_plant, make_station, set_standing_state, standing_command
    scenario = load_scenario(data=f"actuators: {{driver: {driver}}}")
    station = make_station(scenario, visual=False)
    simulator = Simulator(station)
    context = simulator.get_mutable_context()
    set_standing_state(station, context, scenario)
    plant = get_plant(station)
    mass = plant.CalcTotalMass(plant.GetMyContextFromRoot(context))
    command = standing_command(scenario, mass)
    station.GetInputPort("tqbot.command").FixValue(context, command)
    simulator.AdvanceTo(2.0)
    x_drake = station.GetOutputPort("tqbot.state").Eval(context)
    torque_drake = station.GetOutputPort("tqbot.measured_joint_state").Eval(context)[32:]
    tension_drake = station.GetOutputPort("spine.cable_tensions").Eval(context)

    robot = make_mujoco_robot(scenario)
    stepper = MujocoStepper(robot)
    robot.set_drake_state(stepper.data, robot.standing_state())
    stepper.refresh()
    stepper.step(command, 2000)
    x = robot.drake_state(stepper.data.qpos, stepper.data.qvel)
    z = robot.base_q_drake + 6
    assert abs(x[z] - x_drake[z]) < 5e-4, (x[z], x_drake[z])
    legs = np.arange(12).reshape(4, 3)
    np.testing.assert_allclose(stepper.torques[legs[:, 2]], torque_drake[legs[:, 2]], atol=0.3)
    np.testing.assert_allclose(stepper.torques[legs[:, 1]], torque_drake[legs[:, 1]], atol=0.5)
    np.testing.assert_allclose(stepper.torques[legs[:, 0]], torque_drake[legs[:, 0]], atol=1.5)
    np.testing.assert_allclose(stepper.torques[12:], torque_drake[12:], rtol=0.03)
    np.testing.assert_allclose(stepper.tensions, tension_drake, rtol=0.02)
    assert np.abs(stepper.torques[:12]).max() > 3.0  # the legs do carry the robot


def test_only_the_robot_touches_the_world(pair):
    """The segments and feet collide with the ground, nothing of the robot with itself, and
    the legs are visual only (as Drake's collision filter and the URDF's geometry)."""
    scenario, robot, _, _ = pair
    m = robot.model
    robot_geoms = np.flatnonzero(m.geom_contype)
    bodies = {_name(m, mujoco.mjtObj.mjOBJ_BODY, m.geom_bodyid[g]) for g in robot_geoms}
    assert bodies == {"front", "middle", "rear"} | {f"{leg}_foot" for leg in LEG_NAMES}
    assert not (m.geom_conaffinity[robot_geoms]).any()
    world = np.flatnonzero(m.geom_bodyid == 0)
    assert (m.geom_conaffinity[world] == 1).all() and not m.geom_contype[world].any()
    assert MODEL_NAME == "tqbot"


# --- the rough tile: blocks moved after compiling, and the block window ---------------------

ROUGH = "terrain: {kind: rough}\n"


def _foot_block_contacts(stepper):
    """(number of foot–block contacts, the deepest one's penetration [m]) in the data."""
    r, d = stepper.robot, stepper.data
    feet, blocks = set(r.foot_geoms.tolist()), set(r.block_geoms.tolist())
    depths = [-d.contact[k].dist for k in range(d.ncon)
              if {int(d.contact[k].geom1), int(d.contact[k].geom2)} & feet
              and {int(d.contact[k].geom1), int(d.contact[k].geom2)} & blocks]
    return len(depths), max(depths, default=0.0)


@pytest.mark.parametrize("window", [0, 12])
def test_a_block_raised_after_compiling_is_touched_where_it_is(window):
    """MuJoCo's midphase culls by the bounding boxes compiled from the blocks' first poses: a
    foot standing on a block raised later found no contact until it sank to the compiled top
    (mujoco 3.14; every redrawn tile before 2026-12-24). The standing robot on a tile raised
    4 cm above its compiled heights touches the blocks at their new tops, < 1 mm deep (the
    midphase on over the refitted world tree, `refit_world_tree`)."""
    scenario = load_scenario(data=ROUGH + f"physics: {{mujoco: {{block_window: {window}}}}}")
    robot = make_mujoco_robot(scenario)
    stepper = MujocoStepper(robot, copy.deepcopy(robot.model))
    heights = stepper.block_heights + 0.04
    stepper.set_block_heights(heights)
    np.testing.assert_allclose(stepper.block_heights, heights)
    # standing just above the highest block under its feet (`MujocoRobot.standing_state`)
    robot.set_drake_state(stepper.data, robot.standing_state((0.3, -0.2), 0.4, heights))
    stepper.refresh()
    for _ in range(400):  # 0.4 s of settling onto the blocks under a zero motor command
        stepper.step(np.zeros(80))
    count, depth = _foot_block_contacts(stepper)
    assert count >= 2, "no foot rests on the raised blocks"
    assert depth < 1e-3, f"the feet sank {depth * 1e3:.1f} mm into the raised blocks"


def _contact_list(model, data):
    return [(int(c.geom1), int(c.geom2), float(c.dist), tuple(c.pos), tuple(c.frame))
            for c in data.contact[:data.ncon]]


@pytest.mark.parametrize("window", [0, 12])
def test_the_refitted_midphase_finds_the_brute_force_contacts_in_their_order(window):
    """With the blocks moved after compiling (a redrawn tile, the window around another
    spot), MuJoCo's midphase over the refitted world tree (`refit_world_tree`) finds exactly
    the contacts of the brute-force pass (the midphase off), in the same order — what the
    solver is given — at robot poses sunk into the blocks all over the tile. Without the
    refit it misses some (checked: the tile raised 4 cm, as below)."""
    scenario = load_scenario(data=ROUGH + f"physics: {{mujoco: {{block_window: {window}}}}}")
    robot = make_mujoco_robot(scenario)
    stepper = MujocoStepper(robot, copy.deepcopy(robot.model))
    model, data = stepper.model, stepper.data
    assert not model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_MIDPHASE
    brute = copy.deepcopy(model)
    rng = np.random.default_rng(7)
    heights = stepper.block_heights + 0.04
    stepper.set_block_heights(heights)
    half = scenario.terrain.tile_size / 2 - 1.0
    touching = 0
    for x, y in rng.uniform(-half, half, size=(12, 2)):
        state = robot.standing_state((x, y), float(rng.uniform(-np.pi, np.pi)), heights)
        state[robot.base_q_drake + 6] -= 0.06  # sunk 6 cm: the feet and some boxes in the blocks
        robot.set_drake_state(data, state)
        stepper.refresh()  # the window follows (and refits); positions, then collision
        brute.geom_pos[:] = model.geom_pos
        brute.opt.disableflags = model.opt.disableflags | mujoco.mjtDisableBit.mjDSBL_MIDPHASE
        other = mujoco.MjData(brute)
        other.qpos[:] = data.qpos
        mujoco.mj_forward(brute, other)
        found = _contact_list(model, data)
        assert found == _contact_list(brute, other)
        touching += len(found) > 0
    assert touching == 12


def test_the_block_window_is_the_tile_around_the_robot():
    """Every block within W // 2 − 1 blocks of the robot's block is a window geom at that
    block's centre and height; moving the window one block moves one row of geoms only."""
    from tqbot_drake.mujoco_model import BlockWindow, window_origin
    from tqbot_drake.terrain import BLOCK_DEPTH, block_centres

    scenario = load_scenario(data=ROUGH)
    robot = make_mujoco_robot(scenario)
    terrain, W = scenario.terrain, robot.block_window
    assert W == 12 and len(robot.block_geoms) == W * W
    model = copy.deepcopy(robot.model)
    window = BlockWindow(robot, model)
    n, c = terrain.blocks_per_side, block_centres(terrain)
    b = terrain.tile_size / n
    rng = np.random.default_rng(3)
    for x, y in rng.uniform(-terrain.tile_size / 2, terrain.tile_size / 2, size=(20, 2)):
        window.follow(x, y)
        placed = {(round(p[0], 9), round(p[1], 9)): p[2] for p in model.geom_pos[window.geoms]}
        i0, j0 = window_origin(terrain, W, x, y)
        i, j = i0 + W // 2, j0 + W // 2
        reach = W // 2 - 1
        for ii in range(max(i - reach, 0), min(i + reach, n - 1) + 1):
            for jj in range(max(j - reach, 0), min(j + reach, n - 1) + 1):
                z = placed[(round(c[ii], 9), round(c[jj], 9))]
                assert z == pytest.approx(window.heights[ii, jj] - BLOCK_DEPTH / 2)
    x, y = c[20], c[20]
    window.follow(x, y)
    before = model.geom_pos[window.geoms].copy()
    assert window.follow(x + b, y)  # one block on in x
    moved = np.flatnonzero(np.any(model.geom_pos[window.geoms] != before, axis=1))
    assert len(moved) == W  # one row of W geoms went to the far side
    assert not window.follow(x + b + 0.01, y)  # same block: nothing moves


def test_the_block_window_walks_the_full_tiles_trajectory():
    """A trot on a redrawn rough tile with the block window is the trot with every block a
    geom (the midphase over each one's refitted world tree), to 1e-9, with a model of under
    200 geoms against more than 2,304."""
    from tqbot_drake.experiments.learning import prior_constant
    from tqbot_drake.rl.evaluate import episode_reset, evaluation_config
    from tqbot_drake.rl.fast_env import make_env
    from tqbot_drake.rl.tasks import load_config

    action = np.asarray(prior_constant("trot_rough_all"))
    paths = {}
    for window in (0, 12):
        scenario = load_scenario(
            data=f"physics: {{engine: mujoco, mujoco: {{block_window: {window}}}}}")
        env = make_env(task="feedback-all", scenario=scenario,
                       config=evaluation_config(load_config()), terrain="rough",
                       terrain_seed=10 ** 9)
        assert env.model.ngeom < 200 if window else env.model.ngeom > 2304
        seed, options = episode_reset(0, 3)
        env.reset(seed=seed, options=options)
        path = []
        for _ in range(100):  # 2 s
            env.step(action)
            path.append(env.data.qpos[:7].copy())
        paths[window] = np.array(path)
    np.testing.assert_allclose(paths[12], paths[0], atol=1e-9)
    assert np.ptp(paths[0][:, 0]) + np.ptp(paths[0][:, 1]) > 0.02  # it did walk
