"""The simulated testbed as one object: arm + KRC + FRI + game + Kinect, advanced cycle by cycle.

:class:`BallInCupSim` is what the FRI node drives. Each :meth:`BallInCupSim.cycle` is one FRI
cycle: the remote's answer (a :class:`CartesianCommand`, or None for no answer) is accounted by
the FRI state machine; in command mode a valid command becomes the impedance controller's
setpoint (ramped linearly over the cycle, as the KRC interpolates at 1 kHz); then the physics and
the 1 kHz controller run for the cycle and a :class:`Measurement` is returned. Invalid commands
(NaN, non-unit quaternion, outside the workspace box) and commands in monitor mode are rejected
with a reason and the robot holds its pose. Everything is deterministic: the same seed and the
same calls give the same trajectory.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from .camera import LOOKING_ALONG_MINUS_X, CameraFrame, KinectCamera, KinectSpec, SnapshotRenderer
from .kinect_effects import KinectEffects, KinectImaging
from .fri import FriQuality, FriState, FriStateMachine
from .ground_truth import InCupTimer, RimCrossing, RimCrossingDetector, ball_inside_cup
from .impedance import (EXECUTION_STIFFNESS, FEEDFORWARD_MODES, TEACHING_STIFFNESS,
                        CartesianImpedanceController, check_damping, check_stiffness,
                        joint_hold_torque)
from .krc_safety import KrcSafety
from .model import (ARMATURE, BALL_BODY, JOINT_DAMPING, START_JOINT_POSITIONS, VELOCITY_LIMITS,
                    GameGeometry, ModelIndex, hang_ball, load_model)
from .realism import (MEASUREMENT_NOISE, RESET_SWING, START_POSE, ControllerModel, ElasticJoints,
                      ElasticString, StringOverRim, joint_offset, noisy_measurement, repeatability_offset,
                      scene_rng, swing_state)
from .trajectory import minimum_jerk_profile

MODES = ("execution", "teaching")


def stamp_ns(time: float) -> int:
    """The stamp of a sim time, ns, on the microsecond grid.

    MuJoCo's clock adds the 1 ms physics step in floating point, so after minutes of sim time it is
    off the exact grid by nanoseconds; stamps are compared exactly (an FRI answer names the
    measurement it answers) and differences of stamps are divided by the cycle, so they are
    rounded to the microsecond, far below the step and far above the drift.
    """
    return int(round(time * 1e6)) * 1000
#: Largest joint deviation from ``q0`` (rad) at which :meth:`BallInCupSim.reset_ball` takes an arm
#: that was not just moved to the start pose as back at it (the ideal arm, after :meth:`reset`).
START_POSE_TOLERANCE = 1e-3


@dataclass
class SimConfig:
    """Parameters of :class:`BallInCupSim` (SI units, radians); :meth:`from_dict` maps YAML.

    Attributes
    ----------
    timestep : float
        Physics and KRC control step, s.
    cycle_time : float
        FRI cycle, s (1-100 ms, a multiple of ``timestep``; thesis 10 ms).
    handshake_cycles : int
        On-time answers in a row before command mode is entered.
    answer_timeout : float or None
        Latest accepted answer latency, s (None: one cycle).
    execution_stiffness, teaching_stiffness : tuple of 6 float
        Presets of the two modes (N/m for x y z, Nm/rad for the rotations).
    damping : tuple of 6 float
        Normalised damping ratios (0..1).
    null_stiffness, null_damping : float
        Elbow hold in the null space (scaled by the joint inertia), 1/s^2 and 1/s.
    feedforward : {"none", "velocity", "full"}
        "none" is FRI's pose-only Cartesian impedance; the others use the command's velocity
        (and acceleration) as feed-forward.
    interpolate_commands : bool
        Ramp the setpoint linearly over a cycle instead of stepping it.
    dynamics_update_steps : int
        Refresh the controller's inertia-dependent matrices every this many steps.
    start_joint_positions : tuple of 7 float
        Start pose q0 (also the null-space posture).
    workspace_min, workspace_max : tuple of 3 float
        Box of accepted commanded TCP positions, m.
    settle_time : float
        The ball must stay inside the cup this long to count as in the cup, s.
    ball_position_noise : float
        Std of a random horizontal offset of the ball at :meth:`BallInCupSim.reset_ball`, m,
        drawn from the reset seed (0: the ball hangs exactly still).
    camera_enabled : bool
        Render Kinect frames at their rate inside :meth:`BallInCupSim.cycle`.
    reset_swing : float
        Amplitude (m) of the ball's residual pendulum swing after the operator's reset, in a
        direction and phase drawn per rollout (:func:`~.realism.swing_state`); 0 = still.
    start_pose_repeatability : float
        Pose repeatability (m, ISO 9283 ±RP) with which the arm reaches its start pose, drawn per
        rollout (:func:`~.realism.repeatability_offset`); 0 = exactly ``q0``.
    joint_friction : tuple of 7 float
        Coulomb friction of A1..A7, Nm (MuJoCo ``frictionloss``); zeros = none.
    joint_damping : tuple of 7 float
        Viscous friction of A1..A7, Nm s/rad.
    joint_stiffness : tuple of 7 float
        Stiffness of the elastic joints (motor to link), Nm/rad; zeros = rigid joints
        (:class:`~.realism.ElasticJoints`, with ``joint_stiffness_damping`` and the rotor inertia
        :data:`~.model.ARMATURE`).
    joint_stiffness_damping : tuple of 7 float
        Damping of the elastic joints, Nm s/rad.
    controller_mass_error : float
        Relative error of the masses and inertias in the controller's dynamics model
        (:class:`~.realism.ControllerModel`); 0 = the controller knows the plant exactly.
    joint_position_noise, joint_torque_noise : float
        Std of the white noise on the measured joint positions (rad; the TCP pose follows) and
        joint torques (Nm; the external wrench follows), drawn per cycle from the rollout's stream.
    camera : KinectSpec
    side_camera : KinectSpec or None
        A second Kinect (free-space learning, issue 19; e.g. :data:`~.camera.SIDE_KINECT`), rendered
        at its own frame clock with the same effects; None: the one camera of the thesis' setup.
    kinect : KinectEffects
        The Kinect v1's imperfections applied to the rendered frames (all off: the ideal render).
    game : GameGeometry
    seed : int or None
        Seed of the first reset.
    """

    timestep: float = 0.001
    cycle_time: float = 0.01
    handshake_cycles: int = 10
    answer_timeout: float | None = None
    execution_stiffness: tuple = EXECUTION_STIFFNESS
    teaching_stiffness: tuple = TEACHING_STIFFNESS
    damping: tuple = (0.7,) * 6
    null_stiffness: float = 25.0
    null_damping: float = 10.0
    feedforward: str = "none"
    interpolate_commands: bool = True
    dynamics_update_steps: int = 10
    start_joint_positions: tuple = tuple(START_JOINT_POSITIONS)
    workspace_min: tuple = (0.4, -0.5, 0.0)
    workspace_max: tuple = (1.0, 0.6, 0.8)
    settle_time: float = 0.5
    ball_position_noise: float = 0.0
    torque_tolerance: float = 0.05
    velocity_tolerance: float = 0.1
    camera_enabled: bool = False
    reset_swing: float = 0.0
    start_pose_repeatability: float = 0.0
    joint_friction: tuple = (0.0,) * 7
    joint_damping: tuple = (JOINT_DAMPING,) * 7
    joint_stiffness: tuple = (0.0,) * 7
    joint_stiffness_damping: tuple = (0.0,) * 7
    controller_mass_error: float = 0.0
    joint_position_noise: float = 0.0
    joint_torque_noise: float = 0.0
    camera: KinectSpec = field(default_factory=KinectSpec)
    side_camera: KinectSpec | None = None
    kinect: KinectEffects = field(default_factory=KinectEffects)
    game: GameGeometry = field(default_factory=GameGeometry)
    seed: int | None = 0

    def __post_init__(self) -> None:
        steps = self.cycle_time / self.timestep
        if not 0.001 <= self.cycle_time <= 0.1 or abs(steps - round(steps)) > 1e-9:
            raise ValueError(f"cycle_time must be 1..100 ms and a multiple of timestep "
                             f"({self.timestep} s), got {self.cycle_time}")
        check_stiffness(self.execution_stiffness)
        check_stiffness(self.teaching_stiffness)
        check_damping(self.damping)
        if self.feedforward not in FEEDFORWARD_MODES:
            raise ValueError(f"feedforward must be one of {FEEDFORWARD_MODES}")
        if self.dynamics_update_steps < 1:
            raise ValueError("dynamics_update_steps must be >= 1")
        if np.shape(self.start_joint_positions) != (7,):
            raise ValueError("start_joint_positions must have 7 values")
        if np.any(np.asarray(self.workspace_min) >= np.asarray(self.workspace_max)):
            raise ValueError("workspace_min must be below workspace_max on every axis")
        for name in ("joint_friction", "joint_damping", "joint_stiffness", "joint_stiffness_damping"):
            values = np.asarray(getattr(self, name), dtype=float)
            if values.shape != (7,) or np.any(values < 0) or not np.all(np.isfinite(values)):
                raise ValueError(f"{name} must be 7 finite values >= 0, got {getattr(self, name)!r}")
        stiffness = np.asarray(self.joint_stiffness)
        if np.any(stiffness > 0) and not np.all(stiffness > 0):
            raise ValueError("joint_stiffness: all seven joints elastic, or none")
        if not -0.9 <= self.controller_mass_error <= 10.0:
            raise ValueError(f"controller_mass_error must be in [-0.9, 10], got {self.controller_mass_error}")
        for name in ("reset_swing", "start_pose_repeatability", "joint_position_noise", "joint_torque_noise"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        self._check_cameras()

    def _check_cameras(self) -> None:
        if tuple(self.camera.xyaxes) != LOOKING_ALONG_MINUS_X:
            raise ValueError("the default Kinect looks along world -x (its xyaxes are fixed)")
        if self.side_camera is not None and self.side_camera.name == self.camera.name:
            raise ValueError(f"the side camera needs its own name, not '{self.camera.name}'")

    @property
    def cameras(self) -> tuple[KinectSpec, ...]:
        """The rendered Kinects: the default one, then the side one if any."""
        return (self.camera,) if self.side_camera is None else (self.camera, self.side_camera)

    @property
    def elastic_joints(self) -> bool:
        return bool(np.all(np.asarray(self.joint_stiffness) > 0))

    @classmethod
    def from_dict(cls, values: dict) -> SimConfig:
        """Build from a (YAML) mapping; ``camera`` and ``game`` may be nested mappings."""
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = set(values) - known
        if unknown:
            raise ValueError(f"unknown SimConfig keys: {sorted(unknown)}")
        kwargs = {k: tuple(v) if isinstance(v, list) else v for k, v in values.items()}
        for name in ("camera", "side_camera"):
            if isinstance(kwargs.get(name), dict):
                kwargs[name] = KinectSpec(**{k: tuple(v) if isinstance(v, list) else v
                                             for k, v in kwargs[name].items()})
        if isinstance(kwargs.get("kinect"), dict):
            kwargs["kinect"] = KinectEffects(**kwargs["kinect"])
        if isinstance(kwargs.get("game"), dict):
            kwargs["game"] = GameGeometry(**{k: tuple(v) if isinstance(v, list) else v
                                             for k, v in kwargs["game"].items()})
        return cls(**kwargs)


@dataclass
class CartesianCommand:
    """The remote's answer to one FRI cycle (world frame, SI).

    Attributes
    ----------
    position : array (3,)
        Commanded TCP position, m.
    quaternion_xyzw : array (4,)
        Commanded TCP orientation.
    wrench : array (6,)
        Superposed force/torque F_cmd at the TCP, N and Nm.
    velocity, acceleration : array (6,) or None
        TCP twist and its rate; only read by the feed-forward modes.
    """

    position: np.ndarray
    quaternion_xyzw: np.ndarray
    wrench: np.ndarray = field(default_factory=lambda: np.zeros(6))
    velocity: np.ndarray | None = None
    acceleration: np.ndarray | None = None


@dataclass(frozen=True)
class Measurement:
    """What the KRC streams every FRI cycle (world/base frame, SI).

    ``external_wrench`` is the force/torque that the environment (hand, string, ball) exerts on
    the TCP, estimated from the joint torques as the KRC does. ``rejection`` says why this
    cycle's command was not applied; ``frames`` are the Kinect frames rendered during the cycle.
    """

    time: float
    tcp_position: np.ndarray
    tcp_quaternion_xyzw: np.ndarray
    joint_positions: np.ndarray
    joint_velocities: np.ndarray
    joint_torques: np.ndarray
    external_wrench: np.ndarray
    fri_state: FriState
    fri_quality: FriQuality
    fri_event: str
    command_applied: bool
    rejection: str | None
    safety_stop: str | None
    moving_to_start: bool
    frames: tuple[CameraFrame, ...] = ()


@dataclass(frozen=True)
class GroundTruth:
    """Evaluation-only truth: never an input to learning."""

    ball_position: np.ndarray
    ball_velocity: np.ndarray
    rim_centre: np.ndarray
    crossing: RimCrossing | None
    ball_inside_cup: bool
    ball_settled_in_cup: bool


def _wxyz(quaternion_xyzw: ArrayLike) -> np.ndarray:
    x, y, z, w = quaternion_xyzw
    return np.array([w, x, y, z])


def _xyzw(quaternion_wxyz: ArrayLike) -> np.ndarray:
    w, x, y, z = quaternion_wxyz
    return np.array([x, y, z, w])


def _rotated(quaternion_xyzw: np.ndarray, rotation_vector: np.ndarray) -> np.ndarray:
    """``quaternion_xyzw`` turned by the small world-frame rotation ``rotation_vector`` (rad)."""
    turn = np.empty(4)
    angle = float(np.linalg.norm(rotation_vector))
    if angle == 0.0:
        return quaternion_xyzw
    mujoco.mju_axisAngle2Quat(turn, rotation_vector / angle, angle)
    out = np.empty(4)
    mujoco.mju_mulQuat(out, turn, _wxyz(quaternion_xyzw))
    return _xyzw(out)


def _minimum_jerk(q_from: ArrayLike, q_to: ArrayLike,
                  duration: float) -> Callable[[float], tuple[np.ndarray, np.ndarray]]:
    """Joint reference (q, qd) at time t of a minimum-jerk point-to-point motion."""
    q_from, delta = np.asarray(q_from), np.asarray(q_to) - np.asarray(q_from)

    def reference(t: float) -> tuple[np.ndarray, np.ndarray]:
        s, ds, _ = minimum_jerk_profile(t / duration)
        return q_from + s * delta, (ds / duration) * delta

    return reference


class BallInCupSim:
    """Simulated LWR4+ with KRC, FRI, ball-in-a-cup and Kinect (see the package docstring)."""

    def __init__(self, config: SimConfig | None = None) -> None:
        self.config = config = config or SimConfig()
        friction = ({} if tuple(config.joint_friction) == (0.0,) * 7
                    else {"joint_friction": config.joint_friction})
        if tuple(config.joint_damping) != (JOINT_DAMPING,) * 7:
            friction["joint_damping"] = config.joint_damping
        self.model = load_model(config.game, timestep=config.timestep,
                                camera_position=config.camera.position,
                                camera_fovy_deg=config.camera.fovy_deg,
                                image_size=(config.camera.width, config.camera.height),
                                extra_cameras=[(c.name, c.position, c.xyaxes) for c in config.cameras[1:]],
                                **friction)
        self.data = mujoco.MjData(self.model)
        self.index = ModelIndex.from_model(self.model)
        self.steps_per_cycle = round(config.cycle_time / config.timestep)
        self._start_q = np.asarray(config.start_joint_positions, dtype=float)
        self.controller = CartesianImpedanceController(
            self.model, stiffness=config.execution_stiffness, damping=config.damping,
            null_stiffness=config.null_stiffness, null_damping=config.null_damping,
            null_posture=self._start_q, feedforward=config.feedforward)
        self.safety = KrcSafety(config.timestep, torque_tolerance=config.torque_tolerance,
                                velocity_tolerance=config.velocity_tolerance)
        self.crossing_detector = RimCrossingDetector()
        self.in_cup_timer = InCupTimer()
        self._controller_model = (None if config.controller_mass_error == 0.0 else ControllerModel(
            self.model, [b for b in range(1, self.model.nbody) if b != self.model.body(BALL_BODY).id],
            config.controller_mass_error))
        self._elastic = (ElasticJoints(config.joint_stiffness, config.joint_stiffness_damping, ARMATURE)
                         if config.elastic_joints else None)
        game = config.game
        self._string = (ElasticString(game.string_length, game.string_stiffness, game.string_damping)
                        if game.elastic_string else None)
        self._over_rim = (StringOverRim(game.cup_outer_radius, game.cup_inner_radius, game.cup_height)
                          if game.string_over_rim else None)
        self._noise_rollout: tuple[int, float] | None = None  # (rollout, sim time of its reset)
        self._scene_resets = 0
        self._friction_on = any(v > 0 for v in config.joint_friction)
        self._renderers: dict[str, KinectCamera] = {}
        self._snapshot_renderers: dict[str, SnapshotRenderer] = {}
        # the exposures (time, qpos, qvel) of the last cycle, by Kinect name
        self._exposures: dict[str, list[tuple[float, np.ndarray, np.ndarray]]] = {}
        self._cameras = config.cameras  # the 1 kHz loop looks them up every step
        # views into the data the 1 kHz loop reads or writes every step (its cost is Python overhead)
        d, idx = self.data, self.index
        self._step_views = (d.ctrl[:7], d.xpos[idx.tcp_body], d.xmat[idx.tcp_body][2::3],
                            d.xpos[idx.ball_body])
        self.kinect = KinectImaging(config.kinect, config.camera, self.model, self.index.ball_qpos,
                                    self.index.ball_dof, config.game.ball_radius)
        self.reset(config.seed)

    # ----------------------------------------------------------------- state and setup
    @property
    def time(self) -> float:
        return float(self.data.time)

    @property
    def fri(self) -> FriStateMachine:
        return self._fri

    @property
    def mode(self) -> str:
        return self._mode

    @property
    def camera(self) -> KinectCamera:
        """The default Kinect's renderer."""
        return self.renderer(self.config.camera.name)

    def renderer(self, name: str) -> KinectCamera:
        """The renderer of the Kinect named ``name`` (made on first use: an OpenGL context each)."""
        if name not in self._renderers:
            spec = next(c for c in self.config.cameras if c.name == name)
            self._renderers[name] = KinectCamera(self.model, spec)
        return self._renderers[name]

    def _time_exposures(self, now: float) -> None:
        """Each Kinect's next exposure: its own phase after ``now`` (free-running clocks)."""
        self._next_frame_times = {c.name: now + c.first_exposure for c in self.config.cameras}

    def reset(self, seed: int | None = None) -> Measurement:
        """Arm at rest at the start pose, ball hanging still, FRI in monitor mode, execution mode."""
        cfg, d = self.config, self.data
        mujoco.mj_resetData(self.model, d)
        d.qpos[self.index.arm_qpos] = self._start_q
        self._rng = np.random.default_rng(seed)
        self._fri = FriStateMachine(cfg.cycle_time, cfg.handshake_cycles, cfg.answer_timeout)
        self.safety.reset()
        self._joint_reference = None
        self._moving_to_start = False
        self._positioned_at_start = True
        self._time_exposures(0.0)
        self._mode = "execution"
        self._last_quaternion = np.array([0.0, 0.0, 0.0, 1.0])
        self.controller.set_gains(cfg.execution_stiffness, cfg.damping)
        self._seed = seed
        self._scene_resets = 0
        self._noise_rollout = None
        self._reset_scene(rollout=None)
        return self._measure(command_applied=False, rejection=None, frames=())

    def reset_ball(self, rollout: int | None = None) -> Measurement:
        """Reset the scene: ball at rest on the taut string straight below the cup bottom; clears
        the ground truth and the KRC's peak statistics.

        The resets are perfect (the ideal profile): with the arm back at its start pose (a
        :meth:`move_to_start` completed and nothing moved the arm since, or within
        :data:`START_POSE_TOLERANCE` of ``q0``) the whole
        physical state is made the one :meth:`reset` gives — the arm exactly at ``q0`` and at
        rest, the constraint solver's warm start cleared, the Kinect's exposures timed from now —
        so a rollout that follows depends on its commands alone, not on what ran before (a
        resumed trial continues as the uninterrupted one would). Only the clock runs on.

        The realistic profile's scene draws (reset swing, start-pose repeatability, the rollout's
        measurement noise) come from :func:`~.realism.scene_rng` of ``(seed, rollout)``:
        ``rollout`` is the index of the rollout this reset prepares (default: the number of
        earlier ``reset_ball`` calls since :meth:`reset`), so a rollout's scene is the same
        whoever performs it and however often it is repeated.
        """
        rollout = self._scene_resets if rollout is None else int(rollout)
        self._scene_resets += 1
        return self._reset_scene(rollout)

    def _reset_scene(self, rollout: int | None) -> Measurement:
        """:meth:`reset_ball`; ``rollout`` None (the start-up in :meth:`reset`) draws nothing."""
        cfg = self.config
        arm_q = self.data.qpos[self.index.arm_qpos]
        if self._positioned_at_start or np.max(np.abs(arm_q - self._start_q)) <= START_POSE_TOLERANCE:
            self._restore_start_state()
            if rollout is not None and cfg.start_pose_repeatability > 0:
                self._offset_start_pose(scene_rng(self._seed, rollout, START_POSE))
        offset = np.zeros(3)
        if cfg.ball_position_noise > 0:
            offset[:2] = self._rng.normal(0.0, cfg.ball_position_noise, 2)
        self._hang_ball(offset)
        if rollout is not None and cfg.reset_swing > 0:
            self._swing_ball(scene_rng(self._seed, rollout, RESET_SWING))
        if rollout is not None and (cfg.joint_position_noise > 0 or cfg.joint_torque_noise > 0):
            self._noise_rollout = (rollout, self.time)
        # the Kinect's noise and drops of this rollout, from (seed, rollout) like the scene's draws (the
        # start-up's frames use rollout 0's stream; it starts afresh at that rollout's reset)
        self.kinect.start_rollout(self._seed, 0 if rollout is None else rollout)
        self.crossing_detector.reset()
        self.in_cup_timer.reset()
        self.safety.reset_peaks()
        self._hold_measured_pose()
        if self._elastic is not None:
            self._elastic.reset(self.data.qpos[self.index.arm_qpos],
                                self.data.qfrc_bias[self.index.arm_dof])
        return self._measure(command_applied=False, rejection=None, frames=())

    def _hang_ball(self, offset: np.ndarray) -> None:
        """The ball at rest under the cup; an elastic string stretched by the ball's weight (m g / K)."""
        game = self.config.game
        length = None
        if self._string is not None:
            weight = game.ball_mass * float(-self.model.opt.gravity[2])
            length = game.string_length + weight / game.string_stiffness
        hang_ball(self.model, self.data, self.index, offset, length)

    def _swing_ball(self, rng: np.random.Generator) -> None:
        """Release the hanging ball with a residual swing: on the string's sphere, moving along it."""
        d, idx, game = self.data, self.index, self.config.game
        anchor = d.xpos[idx.tcp_body]
        hanging = d.qpos[idx.ball_qpos][:3] - anchor
        radius = float(np.linalg.norm(hanging))
        horizontal, velocity = swing_state(rng, self.config.reset_swing, game.string_length)
        position = hanging + horizontal
        position[2] = -np.sqrt(radius ** 2 - float(horizontal[:2] @ horizontal[:2]))
        radial = position / radius
        d.qpos[idx.ball_qpos.start:idx.ball_qpos.start + 3] = anchor + position
        d.qvel[idx.ball_dof.start:idx.ball_dof.start + 3] = velocity - (velocity @ radial) * radial
        mujoco.mj_forward(self.model, d)

    def _offset_start_pose(self, rng: np.random.Generator) -> None:
        """The arm at rest at ``q0`` plus the joint offset of a TCP offset within the repeatability."""
        d, idx = self.data, self.index
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_comPos(self.model, d)
        jacobian = self.controller.update_jacobian(d)
        dx = repeatability_offset(rng, self.config.start_pose_repeatability)
        d.qpos[idx.arm_qpos] = self._start_q + joint_offset(jacobian, dx)
        mujoco.mj_forward(self.model, d)

    def _settle_at_start(self) -> None:
        """The end of :meth:`move_to_start`: the KRC's positioning at ``q0``.

        The KRC ends a PTP motion at its target to within the LWR4+'s repeatability (±0.05 mm,
        drawn per rollout by :meth:`reset_ball` as ``start_pose_repeatability``) and holds it. The
        simulated joint PD of the motion has not the KRC's integral action: the ideal arm ends within
        microradians (set exactly to ``q0`` at rest here), the realistic one within its friction band
        and the controller model's gravity error, up to ~20 mrad off after a swing and sagging
        while held. So the arm counts as positioned at the start pose until something moves it, and
        :meth:`reset_ball` restores the start state then, as far off as the PD left it.
        """
        d, idx = self.data, self.index
        self._positioned_at_start = True
        if np.max(np.abs(d.qpos[idx.arm_qpos] - self._start_q)) <= START_POSE_TOLERANCE:
            d.qpos[idx.arm_qpos] = self._start_q
            d.qvel[idx.arm_dof] = 0.0
            mujoco.mj_forward(self.model, d)

    def _restore_start_state(self) -> None:
        """The physical state of :meth:`reset` at the current time (FRI and the mode unchanged)."""
        d, now = self.data, self.time
        mujoco.mj_resetData(self.model, d)
        d.time = now
        d.qpos[self.index.arm_qpos] = self._start_q
        self._joint_reference = None
        self._moving_to_start = False
        self._time_exposures(now)
        self._last_quaternion = np.array([0.0, 0.0, 0.0, 1.0])

    def set_mode(self, mode: str) -> None:
        """'teaching' (y, z free: section 5.5) or 'execution' (stiff everywhere)."""
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        self._mode = mode
        if mode == "teaching":
            self._positioned_at_start = False  # a compliant arm is the teacher's to move
        preset = self.config.teaching_stiffness if mode == "teaching" else \
            self.config.execution_stiffness
        self.set_stiffness(preset)

    def set_stiffness(self, stiffness: ArrayLike) -> None:
        """Per-axis Cartesian stiffness (6,); ValueError outside 0..5000 N/m, 0..300 Nm/rad."""
        self.controller.set_gains(stiffness=stiffness)
        self._refresh_after_gain_change()

    def set_damping(self, damping: ArrayLike) -> None:
        """Per-axis normalised damping (6,); ValueError outside 0..1."""
        self.controller.set_gains(damping=damping)
        self._refresh_after_gain_change()

    def _refresh_after_gain_change(self) -> None:
        if self._fri.state is FriState.MONITOR:
            self._hold_measured_pose()  # no jump towards a stale setpoint
        self.controller.update_dynamics(self._control_data())
        self._dynamics_countdown = self.config.dynamics_update_steps

    def request_command_mode(self) -> None:
        """friStart: command mode after ``handshake_cycles`` on-time answers."""
        self._fri.request_command_mode()

    def request_monitor_mode(self) -> None:
        """friStop: back to monitor mode; the robot holds its pose."""
        was_command = self._fri.state is FriState.COMMAND
        self._fri.request_monitor_mode()
        if was_command:
            self._hold_measured_pose()

    def fri_link_lost(self, reason: str) -> None:
        """The remote stopped answering altogether: monitor mode at once, without a cycle.

        A lock-step host calls this when an expected answer never comes, so that a remote that is
        gone changes the FRI state (as on the real KRC) but not the simulated motion.
        """
        was_command = self._fri.state is FriState.COMMAND
        self._fri.request_monitor_mode()
        self._fri.event = f"{reason}: FRI link lost, monitor mode"
        if was_command:
            self._hold_measured_pose()

    def measure(self) -> Measurement:
        """The measurement of the current state, without advancing (no command, no frames)."""
        return self._measure(command_applied=False, rejection=None, frames=())

    def clear_safety_stop(self) -> None:
        """Acknowledge a safety stop: release the brakes, hold the current pose."""
        self.safety.reset()
        self._joint_reference = None
        self._hold_measured_pose()

    def move_to_start(self, wait: bool = True) -> Measurement | None:
        """Joint-space minimum-jerk motion to q0 at half the rated speeds (FRI in monitor mode).

        With ``wait`` the motion and 0.3 s of settling run to completion and the final measurement
        is returned; otherwise the following :meth:`cycle` calls execute it (the node keeps
        streaming) and ``Measurement.moving_to_start`` reports it.
        """
        self.request_monitor_mode()
        self._noise_rollout = None  # the rollout is over; the next reset starts the next one's noise
        q = self.data.qpos[self.index.arm_qpos].copy()
        peak_speed = 1.875 * np.abs(self._start_q - q) / (0.5 * VELOCITY_LIMITS)
        duration = max(0.5, float(peak_speed.max()))
        reference = _minimum_jerk(q, self._start_q, duration)
        t0 = self.time
        self._joint_reference = lambda t: reference(t - t0)
        self._moving_to_start = True
        self._positioned_at_start = False
        self._motion_end = t0 + duration + 0.3
        if not wait:
            return None
        measurement = None
        while self._moving_to_start:
            measurement = self.cycle(render=False)  # the motion's frames are not streamed
        self._exposures = {}
        return measurement

    # ----------------------------------------------------------------- one FRI cycle
    def cycle(self, command: CartesianCommand | None = None, hand_wrench: ArrayLike | None = None,
              latency: float = 0.0, render: bool = True) -> Measurement:
        """Advance exactly one FRI cycle.

        Parameters
        ----------
        command : CartesianCommand or None
            The remote's answer for this cycle; None = no answer.
        hand_wrench : array (6,) or None
            External force/torque on the TCP (world axes, N and Nm), e.g. a teacher's hand,
            constant over the cycle.
        latency : float
            Answer latency, s; answers later than the FRI timeout count as missed.
        render : bool
            Render the Kinect frames due in this cycle into ``Measurement.frames``. With False
            the frames are kept as snapshots of the state at their exposure time and
            :meth:`render_frames` renders them later (a host can answer the FRI cycle first);
            the pixels are the same.
        """
        hand = None
        if hand_wrench is not None:
            hand = np.asarray(hand_wrench, dtype=float)
            if hand.shape != (6,) or not np.isfinite(hand).all():
                raise ValueError(f"hand_wrench must be 6 finite values, got {hand_wrench!r}")
            if np.any(hand):
                self._positioned_at_start = False  # a hand moves the arm off where the KRC put it
        was_command = self._fri.state is FriState.COMMAND
        apply = self._fri.on_cycle(command is not None, latency)
        if was_command and self._fri.state is FriState.MONITOR:
            self._hold_measured_pose()
        rejection = None
        if command is not None:
            if self.safety.stop_reason is not None:
                rejection = f"safety stop active: {self.safety.stop_reason}"
                apply = False
            elif self._moving_to_start:
                rejection, apply = "moving to the start pose: command ignored", False
            elif not apply and self._fri.state is FriState.COMMAND:
                rejection = f"answer not on time: command not applied ({self._fri.event})"
            elif not apply:
                rejection = f"FRI in monitor mode: command ignored ({self._fri.event})"
            else:
                rejection = self._command_problem(command)
                if rejection is None:
                    self._set_target(command)
                else:
                    apply = False
        self._advance(hand)
        frames = self.render_frames() if render else ()
        return self._measure(command_applied=apply, rejection=rejection, frames=frames)

    def render_frames(self) -> tuple[CameraFrame, ...]:
        """Render the Kinect frames of the last cycle (once; then there are none left): the default
        Kinect's, then the side one's, each in exposure order; each frame's ``camera`` names its
        Kinect. All Kinects draw their effects' noise from the one stream of ``self.kinect``, in that
        order (independent devices: independent noise); without a side Kinect the draws are the
        one-camera simulator's."""
        exposed, self._exposures = self._exposures, {}
        frames = []
        for name in (spec.name for spec in self._cameras if spec.name in exposed):
            renderer = self.snapshot_renderer(name)
            for t, qpos, qvel in exposed[name]:
                frame = self.kinect.expose(t, qpos, qvel, renderer)
                if frame is not None:  # None: a dropped frame
                    frames.append(frame if frame.camera == name else dataclasses.replace(frame, camera=name))
        return tuple(frames)

    def snapshot_renderer(self, camera: str | None = None) -> SnapshotRenderer:
        """The renderer of states given by their positions (a Kinect's frames and sub-renders) of the
        Kinect named ``camera`` (None: the default one)."""
        name = self.config.camera.name if camera is None else camera
        if name not in self._snapshot_renderers:
            self._snapshot_renderers[name] = SnapshotRenderer(self.model, self.renderer(name))
        return self._snapshot_renderers[name]

    def _render_snapshot(self, t: float, qpos: np.ndarray, camera: str | None = None) -> CameraFrame:
        """The plain render of the state with positions ``qpos`` at time ``t`` by the Kinect named
        ``camera`` (None: the default one)."""
        return self.snapshot_renderer(camera).render(t, qpos)

    def _command_problem(self, c: CartesianCommand) -> str | None:
        try:
            p = np.asarray(c.position, dtype=float)
            q = np.asarray(c.quaternion_xyzw, dtype=float)
            w = np.asarray(c.wrench, dtype=float)
        except (TypeError, ValueError) as error:
            return f"malformed command: {error}"
        if p.shape != (3,) or q.shape != (4,) or w.shape != (6,):
            return "malformed command: position (3,), quaternion_xyzw (4,), wrench (6,) expected"
        if not (np.isfinite(p).all() and np.isfinite(q).all() and np.isfinite(w).all()):
            return "command contains NaN or inf"
        if abs(np.linalg.norm(q) - 1.0) > 0.01:
            return f"commanded quaternion is not unit (norm {np.linalg.norm(q):.3f})"
        lo, hi = np.asarray(self.config.workspace_min), np.asarray(self.config.workspace_max)
        if np.any(p < lo) or np.any(p > hi):
            return (f"commanded position {np.round(p, 3).tolist()} outside the workspace "
                    f"{lo.tolist()}..{hi.tolist()}")
        needs = {"velocity": ("velocity",), "full": ("velocity", "acceleration")}
        for name in needs.get(self.config.feedforward, ()):
            value = getattr(c, name)
            if value is None or np.shape(value) != (6,) or not np.isfinite(value).all():
                return f"feedforward '{self.config.feedforward}' needs a finite 6-vector {name}"
        return None

    def _set_target(self, c: CartesianCommand) -> None:
        self._positioned_at_start = False
        target_q = _wxyz(np.asarray(c.quaternion_xyzw, dtype=float))
        target_q /= np.linalg.norm(target_q)
        if np.dot(target_q, self._target_quat) < 0:
            target_q = -target_q  # same hemisphere as the previous setpoint
        self._ramp_from = (self._target_pos, self._target_quat)
        self._target_pos = np.asarray(c.position, dtype=float).copy()
        self._target_quat = target_q
        self._target_wrench = np.asarray(c.wrench, dtype=float).copy()
        self._target_velocity = None if c.velocity is None else np.asarray(c.velocity, float)
        self._target_acceleration = (None if c.acceleration is None
                                     else np.asarray(c.acceleration, float))
        self._plan_setpoints()

    def _hold_measured_pose(self) -> None:
        """Setpoint := measured TCP pose, zero superposed wrench and feed-forward."""
        mujoco.mj_kinematics(self.model, self.data)
        self._target_pos = self.data.xpos[self.index.tcp_body].copy()
        self._target_quat = self.data.xquat[self.index.tcp_body].copy()
        self._target_wrench = np.zeros(6)
        self._target_velocity = self._target_acceleration = np.zeros(6)
        self._ramp_from = (self._target_pos, self._target_quat)
        self._plan_setpoints()
        self.controller.update_dynamics(self._control_data())
        self._dynamics_countdown = self.config.dynamics_update_steps

    def _plan_setpoints(self) -> None:
        """Per-step setpoints of the coming cycle: a linear ramp (normalised for the rotation)."""
        n = self.steps_per_cycle
        s = (np.arange(1, n + 1) / n)[:, None] if self.config.interpolate_commands else np.ones((n, 1))
        p0, q0 = self._ramp_from
        self._step_pos = p0 + s * (self._target_pos - p0)
        quats = q0 + s * (self._target_quat - q0)
        self._step_quat = quats / np.linalg.norm(quats, axis=1, keepdims=True)
        self._ramp_from = (self._target_pos, self._target_quat)

    # ----------------------------------------------------------------- inner 1 kHz loop
    def _control_data(self) -> mujoco.MjData:
        """What the controller computes with: the plant's data, or its own model's at the plant's state."""
        if self._controller_model is None:
            return self.data
        return self._controller_model.state_of(self.data)

    def _advance(self, hand: np.ndarray | None) -> None:
        """The cycle's 1 kHz steps: controller, KRC limits, drives, external forces, physics.

        With the realistic profile's effects the controller computes with its own dynamics model
        (``controller_mass_error``), its torque drives the links through the elastic joints
        (``joint_stiffness``), and the elastic string pulls on the cup and the ball; each is off
        (None) in the ideal profile, which then steps exactly as without them.
        """
        m, d, idx, ctrl, safety = self.model, self.data, self.index, self.controller, self.safety
        arm_q, arm_qd = d.qpos[idx.arm_qpos], d.qvel[idx.arm_dof]
        arm_ctrl = self._step_views[0]
        exposures: dict[str, list] = {}  # a cycle's exposures not rendered by the next are gone
        period = self.config.dynamics_update_steps
        for i in range(self.steps_per_cycle):
            mujoco.mj_step1(m, d)
            seen = self._control_data()
            if self._joint_reference is not None:
                tau = joint_hold_torque(m if seen is d else self._controller_model.model, seen, idx,
                                        *self._joint_reference(d.time))
                if hand is not None:
                    ctrl.update_jacobian(seen)
            else:
                self._dynamics_countdown -= 1
                if self._dynamics_countdown <= 0:
                    ctrl.update_dynamics(seen)
                    self._dynamics_countdown = period
                tau = ctrl.torque(seen, self._step_pos[i], self._step_quat[i], self._target_wrench,
                                  self._target_velocity, self._target_acceleration)
            tau = safety.limit(tau, arm_q, arm_qd)
            if self._elastic is not None:  # the motors drive the links through the joints' springs
                tau = self._elastic.step(tau, arm_q, arm_qd, m.opt.timestep)
            arm_ctrl[:] = tau
            if safety.stop_reason is not None and not self._braking():
                self._engage_brakes()
            self._apply_forces(hand)
            self._observe_step(exposures)
            mujoco.mj_step2(m, d)
        if hand is None and self._string is None:
            d.qfrc_applied[idx.arm_dof] = 0.0
        self._end_cycle(exposures)

    def _apply_forces(self, hand: np.ndarray | None) -> None:
        """The hand's wrench and the elastic string's tension as generalised forces of this step."""
        d, idx = self.data, self.index
        if self._string is None:
            if hand is not None:
                d.qfrc_applied[idx.arm_dof] = self.controller.jacobian.T @ hand
            return
        length, velocity, jacobian = self.string_kinematics()
        tension = self._string.tension(length, velocity)
        d.qfrc_applied[:] = -tension * jacobian
        if hand is not None:
            d.qfrc_applied[idx.arm_dof] += self.controller.jacobian.T @ hand

    def string_kinematics(self) -> tuple[float, float, np.ndarray]:
        """The string's length (m), its rate (m/s) and its Jacobian :math:`\\partial L/\\partial q` (nv,).

        The straight tendon's (MuJoCo's ``ten_length``, ``ten_velocity``, ``ten_J``), or with
        ``string_over_rim`` the path over the cup (:class:`~.realism.StringOverRim`): :math:`L`
        depends on the ball's position in the cup frame only, and its gradient there is the unit
        vector ``u`` from the last contact ``c`` to the ball, so
        :math:`\\partial L/\\partial q = u^T (J_{ball} - J_{cup}(c))`, the point Jacobians of the
        ball's centre and of the cup's point at ``c`` (the cup's rotation about ``c`` moves the ball
        at right angles to ``u``). Needs current kinematics (``mj_step1``).
        """
        m, d, idx = self.model, self.data, self.index
        straight = (float(d.ten_length[idx.string]), float(d.ten_velocity[idx.string]),
                    d.ten_J.reshape(m.ntendon, m.nv)[idx.string])
        if self._over_rim is None:
            return straight
        rotation, origin = d.xmat[idx.tcp_body].reshape(3, 3), d.xpos[idx.tcp_body]
        ball = d.xpos[idx.ball_body]
        in_cup_frame = rotation.T @ (ball - origin)
        if in_cup_frame[2] <= 0.0:  # below the bottom the straight tendon is the path: MuJoCo's, cheaper
            return straight
        length, contact = self._over_rim.length_and_contact(in_cup_frame)
        contact_world = origin + rotation @ contact
        direction = (ball - contact_world) / np.linalg.norm(ball - contact_world)
        ball_jacobian, cup_jacobian = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mujoco.mj_jac(m, d, ball_jacobian, None, ball, idx.ball_body)
        mujoco.mj_jac(m, d, cup_jacobian, None, contact_world, idx.tcp_body)
        jacobian = direction @ (ball_jacobian - cup_jacobian)
        return length, float(jacobian @ d.qvel), jacobian

    def _observe_step(self, exposures: dict) -> None:
        """The rim-crossing detector and each Kinect's exposures, after ``mj_step1``."""
        d, detector = self.data, self.crossing_detector
        if detector.crossing is None:
            _, cup, cup_axis, ball = self._step_views
            rim = cup + self.config.game.cup_height * cup_axis
            detector.update(d.time, ball[1] - rim[1], ball[2] - rim[2], ball[0] - rim[0])
        if not self.config.camera_enabled:
            return
        for spec in self._cameras:
            if d.time >= self._next_frame_times[spec.name] - 1e-9:
                exposures.setdefault(spec.name, []).append(  # after mj_step1
                    (float(d.time), d.qpos.copy(), d.qvel.copy()))
                self._next_frame_times[spec.name] += 1.0 / spec.frame_rate

    def _end_cycle(self, exposures: dict) -> None:
        """After the cycle's steps: the in-cup timer, the end of a start-pose motion, the frames."""
        d = self.data
        mujoco.mj_forward(self.model, d)
        self.in_cup_timer.update(d.time, self._ball_inside())
        if self._moving_to_start and d.time >= self._motion_end:
            self._moving_to_start = False
            self._joint_reference = None
            self._settle_at_start()
            self._hold_measured_pose()
        self._exposures = exposures

    def _braking(self) -> bool:
        return self._joint_reference is not None and not self._moving_to_start

    def _engage_brakes(self) -> None:
        self._fri.request_monitor_mode()
        self._fri.event = f"safety stop: {self.safety.stop_reason}"
        self._moving_to_start = False
        self._positioned_at_start = False
        q_stop = self.data.qpos[self.index.arm_qpos].copy()
        self._joint_reference = lambda t: (q_stop, None)

    # ----------------------------------------------------------------- outputs
    def _ball_inside(self) -> bool:
        d, idx, game = self.data, self.index, self.config.game
        return ball_inside_cup(d.xpos[idx.ball_body], d.xpos[idx.tcp_body],
                               d.xmat[idx.tcp_body].reshape(3, 3),
                               inner_radius=game.cup_inner_radius, height=game.cup_height)

    def _measure(self, *, command_applied: bool, rejection: str | None,
                 frames: tuple[CameraFrame, ...]) -> Measurement:
        d, idx = self.data, self.index
        jac = self.controller.update_jacobian(d)
        tau_ext = d.qfrc_constraint[idx.arm_dof] + d.qfrc_applied[idx.arm_dof]
        if self._friction_on:  # the joints' own friction is no external force
            tau_ext = tau_ext - self._friction_torque()
        position, quaternion = d.xpos[idx.tcp_body].copy(), self._continuous_quaternion()
        joints, torques = d.qpos[idx.arm_qpos].copy(), d.actuator_force[:7].copy()
        if self._noise_rollout is not None and self.time > self._noise_rollout[1]:
            cfg = self.config
            dq, twist, dtau = noisy_measurement(self._noise_generator(), jac, cfg.joint_position_noise,
                                                cfg.joint_torque_noise)
            joints, position, quaternion = joints + dq, position + twist[:3], _rotated(quaternion, twist[3:])
            torques, tau_ext = torques + dtau, tau_ext + dtau
        wrench = np.linalg.lstsq(jac.T, tau_ext, rcond=None)[0]
        return Measurement(
            time=float(d.time),
            tcp_position=position,
            tcp_quaternion_xyzw=quaternion,
            joint_positions=joints,
            joint_velocities=d.qvel[idx.arm_dof].copy(),
            joint_torques=torques,
            external_wrench=wrench,
            fri_state=self._fri.state,
            fri_quality=self._fri.quality,
            fri_event=self._fri.event,
            command_applied=bool(command_applied),
            rejection=rejection,
            safety_stop=self.safety.stop_reason,
            moving_to_start=self._moving_to_start,
            frames=frames,
        )

    def _noise_generator(self) -> np.random.Generator:
        """The measurement noise's generator for this cycle: ``(seed, rollout, MEASUREMENT_NOISE,
        cycle)``, the cycle counted from the rollout's reset, so a measurement's noise does not depend
        on how often a host asked for measurements in between (the node answers services with one).

        The noise runs from the first cycle after a reset until the next :meth:`move_to_start`: the
        measurements at the reset instant (the move's last one and the reset's share a stamp, and a
        host may keep either) are exact, so every host records the same rollout."""
        rollout, since = self._noise_rollout
        cycle = int(round((self.time - since) / self.config.cycle_time))
        seed = 0 if self._seed is None else int(self._seed)
        return np.random.default_rng([seed, rollout, MEASUREMENT_NOISE, cycle])

    def _friction_torque(self) -> np.ndarray:
        """The arm joints' Coulomb friction torques of the last step (MuJoCo's frictionloss rows)."""
        d, idx = self.data, self.index
        torque = np.zeros(self.model.nv)
        rows = d.efc_type[:d.nefc] == mujoco.mjtConstraint.mjCNSTR_FRICTION_DOF
        np.add.at(torque, d.efc_id[:d.nefc][rows], d.efc_force[:d.nefc][rows])
        return torque[idx.arm_dof]

    def _continuous_quaternion(self) -> np.ndarray:
        """Measured TCP quaternion (x, y, z, w), sign kept continuous from w >= 0 at reset."""
        q = _xyzw(self.data.xquat[self.index.tcp_body])
        if np.dot(q, self._last_quaternion) < 0:
            q = -q
        self._last_quaternion = q
        return q

    def ground_truth(self) -> GroundTruth:
        """Ball state, rim centre, first downward rim crossing and in-cup status (evaluation only)."""
        d, idx = self.data, self.index
        rim = d.xpos[idx.tcp_body] + self.config.game.cup_height * d.xmat[idx.tcp_body][2::3]
        return GroundTruth(
            ball_position=d.xpos[idx.ball_body].copy(),
            ball_velocity=d.qvel[idx.ball_dof][:3].copy(),
            rim_centre=rim,
            crossing=self.crossing_detector.crossing,
            ball_inside_cup=self._ball_inside(),
            ball_settled_in_cup=self.in_cup_timer.settled(self.config.settle_time),
        )

    def ground_truth_report(self) -> dict:
        """:meth:`ground_truth` and the KRC's peak statistics as plain values (the simulator's
        ``/sim/ground_truth`` answer; evaluation only)."""
        truth = self.ground_truth()
        crossing = truth.crossing
        return {
            "time": round(self.time, 6),
            "ball_in_cup": bool(truth.ball_settled_in_cup),
            "ball_inside_cup": bool(truth.ball_inside_cup),
            "crossing_distance": None if crossing is None else float(crossing.distance),
            "crossing_time": None if crossing is None else float(crossing.time),
            "crossing_x_distance": None if crossing is None else float(crossing.x_distance),
            "ball_position": [float(v) for v in truth.ball_position],
            "peak_joint_speed_ratio": float(np.max(self.safety.peak_velocity_ratio)),
            "peak_joint_torque_ratio": float(np.max(self.safety.peak_torque_ratio)),
            "safety_stop": self.safety.stop_reason,
        }

    def render(self) -> CameraFrame:
        """Render the Kinect now (independent of its 30 Hz schedule; the plain render, without
        ``config.kinect``'s effects)."""
        mujoco.mj_kinematics(self.model, self.data)
        return self.camera.render(self.data)

    def close(self) -> None:
        for renderer in self._renderers.values():
            renderer.close()
        self._renderers.clear()
        self._snapshot_renderers.clear()
