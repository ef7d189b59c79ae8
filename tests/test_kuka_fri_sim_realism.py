"""The realistic profile's arm, scene and string effects (bic_ros.kuka_fri_sim.realism and their use in
BallInCupSim): each is off in the ideal profile and each does, measurably, what it says.

Closed forms: a hanging ball stretches the elastic string by m g / K; the drop test gives the
restitution asked for; a static load deflects an elastic joint by tau / K and the motor oscillates at
sqrt(K / B) against a held link; a torque below the Coulomb friction does not move a joint and the
friction read back is the torque applied; the controller's dynamics model with masses (1 + e) has
(1 + e) times the plant's gravity torques; the drag on the moving ball is 1/2 rho C_D A v^2; a reset
swing of amplitude A has the pendulum energy of amplitude A; the measurement noise has its std.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from bic_ros.kuka_fri_sim.model import (ARMATURE, BALL_BODY, START_JOINT_POSITIONS, GameGeometry,
                                        ModelIndex, build_mjcf, load_model, measure_restitution)
from bic_ros.kuka_fri_sim.realism import (GRAVITY, START_POSE, ControllerModel, ElasticJoints,
                                          ElasticString, repeatability_offset, scene_rng)
from bic_ros.kuka_fri_sim.sim import BallInCupSim, SimConfig
from bic_ros.learning.trial import node_values
from bic_ros.params import SCHEMAS
from bic_ros.params.nodes import FRI_SIM, sim_config
from bic_ros.params.profiles import load_profile

EFFECTS = ("reset_swing", "start_pose_repeatability", "joint_friction", "joint_damping", "joint_stiffness",
           "joint_stiffness_damping", "controller_mass_error", "joint_position_noise", "joint_torque_noise",
           "string_stiffness", "string_damping", "string_over_rim", "ball_restitution", "air_drag")


def realistic_config(**changes) -> SimConfig:
    values = node_values("fri_sim", load_profile("realistic", SCHEMAS)["fri_sim"])
    return dataclasses.replace(sim_config(values), **changes)


# -- off in ideal ---------------------------------------------------------------------------------
def test_every_effect_is_a_declared_parameter_whose_default_is_the_ideal_simulator():
    ideal = sim_config(node_values("fri_sim", load_profile("ideal", SCHEMAS).get("fri_sim")))
    plain = SimConfig(camera_enabled=ideal.camera_enabled)
    assert ideal == plain  # the schema's defaults are SimConfig's own: nothing switched on
    assert set(EFFECTS) <= set(FRI_SIM.names)
    assert set(load_profile("realistic", SCHEMAS)["fri_sim"]) >= set(EFFECTS) - {"joint_damping"}
    sim = BallInCupSim(plain)
    assert sim._controller_model is sim._elastic is sim._string is sim._over_rim is None
    assert not sim._friction_on


def test_the_ideal_model_is_the_mjcf_without_any_effect_attribute():
    text = build_mjcf(GameGeometry())
    for attribute in ("frictionloss", "fluidshape", "density", "viscosity"):
        assert attribute not in text
    assert 'range="0 0.42"' in text  # the inextensible string's limit


# -- string and ball ------------------------------------------------------------------------------
def test_the_string_only_pulls():
    string = ElasticString(length=0.42, stiffness=2000.0, damping=0.5)
    assert string.tension(0.41, 3.0) == 0.0  # slack: no force, whatever the speed
    assert string.tension(0.421, 0.0) == pytest.approx(2.0)
    assert string.tension(0.421, -10.0) == 0.0  # a string does not push


def test_a_hanging_ball_stretches_the_elastic_string_by_its_weight_over_the_stiffness():
    stiffness = 1870.0
    sim = BallInCupSim(SimConfig(game=GameGeometry(string_stiffness=stiffness, string_damping=0.44)))
    sim.move_to_start(wait=True)
    sim.reset_ball(0)
    for _ in range(100):  # 1 s: the string's mode (425 rad/s, damping ratio 0.05) has died out
        sim.cycle(None, render=False)
    game, d = sim.config.game, sim.data
    stretch = d.ten_length[sim.index.string] - game.string_length
    assert stretch == pytest.approx(game.ball_mass * GRAVITY / stiffness, rel=1e-3)
    assert "range" not in build_mjcf(sim.config.game).split("<spatial")[1].split(">")[0]  # no limit


def test_the_drop_test_gives_the_restitution_asked_for():
    assert measure_restitution(GameGeometry()) == pytest.approx(0.26, abs=0.01)  # the ideal model's
    for restitution in (0.5, 0.7):
        measured = measure_restitution(GameGeometry(ball_restitution=restitution))
        assert measured == pytest.approx(restitution, abs=2e-3)


def test_air_drag_on_the_flying_ball_is_half_rho_cd_a_v_squared():
    game = GameGeometry(air_drag=True)
    model = load_model(game)
    data = mujoco.MjData(model)
    index = ModelIndex.from_model(model)
    data.qpos[index.ball_qpos] = [0.7, 0.05, -1.0, 1.0, 0.0, 0.0, 0.0]
    speed = 5.0
    data.qvel[index.ball_dof.start] = speed
    mujoco.mj_forward(model, data)
    expected = 0.5 * 1.204 * 0.47 * np.pi * game.ball_radius ** 2 * speed ** 2
    # the rest (0.5 % at 5 m/s) is the model's viscous term
    assert -data.qfrc_passive[index.ball_dof.start] == pytest.approx(expected, rel=0.01)
    assert np.all(mujoco.MjData(load_model()).qfrc_passive == 0.0)  # no air in the ideal model


# -- arm and controller -----------------------------------------------------------------------------
def test_a_static_load_deflects_an_elastic_joint_by_the_torque_over_the_stiffness():
    stiffness = np.full(7, 1e4)
    joints = ElasticJoints(stiffness, np.full(7, 5.0), ARMATURE)
    joints.reset(np.zeros(7))
    torque = np.array([30.0, -20.0, 10.0, 5.0, -3.0, 1.0, 0.5])
    for _ in range(5000):  # the link held at 0: the motor settles where the spring carries the torque
        link_torque = joints.step(torque, np.zeros(7), np.zeros(7), 0.001)
    np.testing.assert_allclose(joints.theta, torque / stiffness, rtol=1e-6)
    np.testing.assert_allclose(link_torque, torque, rtol=1e-6)


def test_an_elastic_joints_motor_oscillates_at_sqrt_k_over_b_against_a_held_link():
    stiffness, inertia, dt = 1e4, 0.3, 1e-5
    joints = ElasticJoints(np.full(7, stiffness), np.zeros(7), np.full(7, inertia))
    joints.reset(np.zeros(7), np.full(7, 1.0))  # released deflected by 1/K
    crossings, previous = [], joints.theta[0]
    for step in range(1, 40000):
        joints.step(np.zeros(7), np.zeros(7), np.zeros(7), dt)
        if previous > 0 >= joints.theta[0] or previous < 0 <= joints.theta[0]:
            crossings.append(step * dt)
        previous = joints.theta[0]
    period = 2 * np.mean(np.diff(crossings))
    assert 2 * np.pi / period == pytest.approx(np.sqrt(stiffness / inertia), rel=1e-3)


def test_a_torque_below_the_coulomb_friction_leaves_the_joint_still_and_is_read_back_as_friction():
    friction = (2.0,) * 7
    sim = BallInCupSim(SimConfig(joint_friction=friction))
    d, idx = sim.data, sim.index
    mujoco.mj_forward(sim.model, d)
    for push, moves in ((1.5, False), (4.0, True)):
        d.qpos[idx.arm_qpos], d.qvel[:] = START_JOINT_POSITIONS, 0.0
        for _ in range(200):
            mujoco.mj_step1(sim.model, d)
            d.ctrl[:7] = d.qfrc_bias[idx.arm_dof]  # gravity compensated exactly
            d.qfrc_applied[idx.arm_dof.start] = push  # on A1
            mujoco.mj_step2(sim.model, d)
        moved = abs(d.qpos[idx.arm_qpos.start] - START_JOINT_POSITIONS[0])
        assert bool(moved > 1e-2) is moves, f"A1 pushed with {push} Nm against 2 Nm of friction: {moved} rad"
        if not moves:
            mujoco.mj_forward(sim.model, d)
            assert sim._friction_torque()[0] == pytest.approx(-push, rel=1e-2)


def test_the_controllers_model_with_heavier_links_has_proportionally_larger_gravity_torques():
    model = load_model()
    data = mujoco.MjData(model)
    index = ModelIndex.from_model(model)
    data.qpos[index.arm_qpos] = START_JOINT_POSITIONS
    mujoco.mj_forward(model, data)
    arm_bodies = [b for b in range(1, model.nbody) if b != model.body(BALL_BODY).id]
    believed = ControllerModel(model, arm_bodies, 0.1).state_of(data)
    np.testing.assert_allclose(believed.qfrc_bias[index.arm_dof], 1.1 * data.qfrc_bias[index.arm_dof],
                               rtol=1e-9)
    np.testing.assert_allclose(believed.xpos, data.xpos)  # the same geometry: the same kinematics


def test_measurement_noise_has_its_std_and_leaves_the_true_state_alone():
    sigma_q, sigma_tau, n = 1e-4, 0.2, 4000
    sim = BallInCupSim(SimConfig(joint_position_noise=sigma_q, joint_torque_noise=sigma_tau))
    sim.reset_ball(0)
    q_err, tau_err = [], []
    for _ in range(n):
        m = sim.cycle(None, render=False)  # holding still: one noise sample per cycle
        q_err.append(m.joint_positions - sim.data.qpos[sim.index.arm_qpos])
        tau_err.append(m.joint_torques - sim.data.actuator_force[:7])
    # 4000 samples: the sample std is within 3 standard errors (3 / sqrt(2 n) = 3.4 %) of sigma
    np.testing.assert_allclose(np.std(q_err, axis=0), sigma_q, rtol=0.034)
    np.testing.assert_allclose(np.std(tau_err, axis=0), sigma_tau, rtol=0.034)
    np.testing.assert_array_equal(sim.measure().joint_positions, sim.measure().joint_positions)  # one cycle,
    # one sample, however often it is asked for; and no noise at all in the ideal profile:
    ideal = BallInCupSim(SimConfig())
    ideal.reset_ball(0)
    np.testing.assert_array_equal(ideal.cycle(None, render=False).joint_positions,
                                  ideal.data.qpos[ideal.index.arm_qpos])


# -- scene ----------------------------------------------------------------------------------------
def test_a_reset_swing_has_the_pendulum_energy_of_its_amplitude():
    amplitude = 0.005
    sim = BallInCupSim(SimConfig(reset_swing=amplitude))
    sim.move_to_start(wait=True)
    omega = np.sqrt(GRAVITY / sim.config.game.string_length)
    for rollout in range(5):
        sim.move_to_start(wait=True)
        sim.reset_ball(rollout)
        d, idx = sim.data, sim.index
        offset = d.xpos[idx.ball_body][:2] - d.xpos[idx.tcp_body][:2]
        velocity = d.qvel[idx.ball_dof][:2]
        assert np.hypot(np.linalg.norm(offset), np.linalg.norm(velocity) / omega) == \
            pytest.approx(amplitude, rel=1e-3)  # small-angle pendulum: x^2 + (v / omega)^2 = A^2
        assert np.linalg.norm(d.xpos[idx.ball_body] - d.xpos[idx.tcp_body]) == \
            pytest.approx(sim.config.game.string_length, abs=1e-9)  # on the taut string


def test_a_rollouts_scene_depends_on_the_seed_and_its_index_only():
    config = SimConfig(reset_swing=0.005, start_pose_repeatability=5e-5, seed=7)

    def scene(sim, rollout):
        sim.move_to_start(wait=True)
        sim.reset_ball(rollout)
        return sim.data.qpos.copy(), sim.data.qvel.copy()

    straight = BallInCupSim(config)
    states = [scene(straight, k) for k in range(3)]
    resumed = BallInCupSim(config)  # a new simulator that starts at rollout 2, as a resumed trial does
    np.testing.assert_array_equal(scene(resumed, 2)[0], states[2][0])
    np.testing.assert_array_equal(scene(resumed, 2)[1], states[2][1])
    assert not np.array_equal(states[0][0], states[1][0])
    counted = BallInCupSim(config)  # without an index the resets are counted
    np.testing.assert_array_equal(scene(counted, None)[0], states[0][0])


def test_under_the_realistic_arm_a_rollout_runs_as_a_resumed_trial_runs_it():
    """The move to the start pose ends where the KRC's positioning ends it, whatever ran before.

    Under the realistic arm (joint friction, a 10 % heavier controller model, elastic joints) the
    simulated joint PD of the move stops up to ~20 mrad off q0 after a swing, and the scene was then
    not restored: each rollout started where the one before left the arm, and a resumed trial (a
    new simulator at rollout k) diverged from the uninterrupted one (seed 1 of the free-space run
    at f65a5b2, from its rollout 31 on). Now rollout 2 after rollouts 0 and 1 is, state and swing,
    rollout 2 of a new simulator.
    """
    from bic_ros.kuka_fri_sim.sim import CartesianCommand

    def swing(sim, rollout):
        sim.move_to_start(wait=True)
        m = sim.reset_ball(rollout)
        start_state = sim.data.qpos.copy(), sim.data.qvel.copy()
        sim.request_command_mode()
        start, path = m.tcp_position.copy(), []
        for k in range(150):
            target = start + np.array([0.02 * np.sin(0.05 * k), 0.15 * np.sin(0.06 * k),
                                       0.1 * np.sin(0.04 * k)])
            m = sim.cycle(CartesianCommand(position=target, quaternion_xyzw=np.array([0.0, 0, 0, 1])),
                          render=False)
            path.append(m.joint_positions.copy())
        sim.request_monitor_mode()
        return start_state, np.array(path)

    config = realistic_config(seed=2, camera_enabled=False)
    straight = BallInCupSim(config)
    swing(straight, 0)
    swing(straight, 1)
    assert np.max(np.abs(straight.data.qpos[straight.index.arm_qpos] - straight._start_q)) > 1e-2  # far off
    (q, v), path = swing(straight, 2)
    (q_resumed, v_resumed), path_resumed = swing(BallInCupSim(config), 2)
    np.testing.assert_array_equal(q, q_resumed)
    np.testing.assert_array_equal(v, v_resumed)
    np.testing.assert_array_equal(path, path_resumed)
    arm = straight.index.arm_qpos
    assert np.max(np.abs(q[arm] - straight._start_q)) < 1e-4  # q0 + the repeatability's offset only
    assert not np.any(v[straight.index.arm_dof])  # at rest


def test_the_start_pose_is_reached_within_the_repeatability_drawn_for_the_rollout():
    repeatability = 5e-4
    ideal = BallInCupSim(SimConfig(seed=4))
    ideal.reset_ball(3)
    sim = BallInCupSim(SimConfig(seed=4, start_pose_repeatability=repeatability))
    sim.reset_ball(3)
    moved = sim.data.xpos[sim.index.tcp_body] - ideal.data.xpos[ideal.index.tcp_body]
    expected = repeatability_offset(scene_rng(4, 3, START_POSE), repeatability)
    np.testing.assert_allclose(moved, expected, atol=1e-3 * np.linalg.norm(expected))
    assert np.all(np.abs(expected) < repeatability)  # sigma = RP / 3


def test_the_realistic_profile_runs_deterministically():
    from bic_ros.kuka_fri_sim.sim import CartesianCommand

    def rollout():
        sim = BallInCupSim(realistic_config(seed=2))
        sim.move_to_start(wait=True)
        m = sim.reset_ball(0)
        sim.request_command_mode()
        start = m.tcp_position.copy()
        for k in range(150):
            target = start + np.array([0.0, 0.15 * np.sin(0.06 * k), 0.1 * np.sin(0.04 * k)])
            m = sim.cycle(CartesianCommand(position=target, quaternion_xyzw=np.array([0.0, 0, 0, 1])),
                          render=False)
        assert m.safety_stop is None
        return sim.data.qpos.copy(), m.tcp_position

    first, second = rollout(), rollout()
    np.testing.assert_array_equal(first[0], second[0])
    np.testing.assert_array_equal(first[1], second[1])


# -- FRI link (real time) ---------------------------------------------------------------------------
def test_the_link_delay_has_its_mean_and_std_and_can_make_an_answer_late():
    from bic_ros.kuka_fri_sim.fri import FriStateMachine, LinkDelay

    assert LinkDelay().delay() == 0.0 and not LinkDelay().enabled
    link = LinkDelay(0.5e-3, 0.1e-3, seed=1)
    delays = np.array([link.delay() for _ in range(4000)])
    assert delays.min() >= 0.0
    # 4000 draws, 5 standard deviations below the mean: the clipping at 0 changes nothing measurable
    assert delays.mean() == pytest.approx(0.5e-3, abs=3 * 0.1e-3 / np.sqrt(4000))
    assert delays.std() == pytest.approx(0.1e-3, rel=0.034)
    fri = FriStateMachine(0.01, handshake_cycles=1)
    fri.request_command_mode()
    assert fri.on_cycle(True, 0.009)
    assert not fri.on_cycle(True, 0.009 + LinkDelay(2e-3, 0.0).delay())  # 11 ms > the 10 ms timeout
