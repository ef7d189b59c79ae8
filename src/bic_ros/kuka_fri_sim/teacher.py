"""A simulated human teacher for kinesthetic teaching (thesis section 5.5, "Recording Phase").

In the thesis' teaching mode the arm is compliant in y and z only; the person grabs it and performs
the motion. In free space (issue 19) the teaching mode is compliant in x too and the path has x
strokes. Here the person is a hand model: a spring-damper that pulls the TCP towards a reference
path, with the imperfections of a real hand (limited stiffness, tremor, reaction delay).

Reference path (:class:`TeacherPath`): a chain of minimum-jerk strokes in the y-z plane (or in
x, y and z), relative to the TCP position when the demonstration starts. Stroke ``k`` of duration
``T_k`` moves by :math:`\\Delta_k = (\\Delta y_k, \\Delta z_k)` (or
:math:`(\\Delta x_k, \\Delta y_k, \\Delta z_k)`) and stops:

.. math:: r(t) = v_k + s\\big((t - t_k)/T_k\\big)\\,\\Delta_k,\\qquad t_k \\le t < t_k + T_k,

with the via point :math:`v_k = \\sum_{j<k} \\Delta_j`, the stroke start
:math:`t_k = \\sum_{j<k} T_j` and the minimum-jerk profile ``s`` of
:func:`~bic_ros.kuka_fri_sim.trajectory.minimum_jerk_profile`. After the last stroke the hand
holds the end point for ``hold_time``.

Hand (:class:`HandModel`), force on the TCP along the path's axes (world y and z, or x, y and z):

.. math:: F(t) = K\\,e(t) + D\\,\\dot e(t) + K_f\\,e(t - \\tau) + f_{tremor}(t),
          \\qquad e(t) = p_0 + r(t - t_0) - p(t),

with ``p`` the measured TCP position, :math:`\\dot p` its finite difference between calls,
zero force along an axis the path does not move (x of a y-z path) and zero torque. ``K`` and ``D``
are the arm's *intrinsic* impedance (muscle
and tendon visco-elasticity): it acts on the error at once, without a sensory delay. ``K_f`` is a
*corrective* stiffness that acts on the error the hand sensed :math:`\\tau` ago (a reflex or
visuomotor loop), interpolated linearly between the calls' errors (before the first call: the
first error). A pure delay of the reference itself would only shift the demonstration in time, so
the delay sits where it acts: in the feedback. The static stiffness, once the delayed loop has
caught up, is :math:`K + K_f`. With ``K_f = 0`` the hand is the delay-free spring-damper of before.

The tremor is white noise filtered to a band: per axis an Ornstein-Uhlenbeck process rotating at
:math:`\\omega_0 = 2\\pi f_0` (the real part of a complex OU process), discretised exactly,

.. math:: \\begin{pmatrix} f \\\\ g \\end{pmatrix}_{k+1} = a\\,R(\\omega_0 \\Delta t)
          \\begin{pmatrix} f \\\\ g \\end{pmatrix}_k + \\sigma\\sqrt{1 - a^2}\\,\\xi_k,
          \\qquad a = e^{-2\\pi f_c\\,\\Delta t},

with ``R`` a rotation and ``g`` the quadrature component (its noise from a second stream of the
seed, so ``f`` draws the same numbers whatever ``f_0``). The force ``f`` has the stationary std
:math:`\\sigma` for any call interval :math:`\\Delta t` and the autocorrelation
:math:`\\sigma^2 e^{-2\\pi f_c |s|}\\cos(\\omega_0 s)`: its spectrum is a Lorentzian peak at
:math:`f_0` whose power falls by half at :math:`f_0 \\pm f_c` (for :math:`f_0 \\gg f_c`; for
:math:`f_0 = 0`, a low-pass with corner :math:`f_c`).

The defaults are the hand the shipped reference path was optimised with (2000 N/m, no delayed
loop, a 0.7 N low-pass tremor); the realistic profile gives it human values with their sources
(docs/results/teacher/README.md).

:func:`demonstrate` performs a whole demonstration through :class:`~.sim.BallInCupSim`; the
ROS teacher node drives the same :class:`HandModel` from the measured poses it receives.
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from numpy.typing import ArrayLike

from .ground_truth import RimCrossing
from .sim import BallInCupSim
from .trajectory import minimum_jerk_profile


@dataclass(frozen=True)
class TeacherPath:
    """Minimum-jerk strokes in the y-z plane or in free space, relative to the start point (module
    docstring).

    Attributes
    ----------
    strokes : tuple of (duration_s, dy_m, dz_m) or of (duration_s, dx_m, dy_m, dz_m)
        The strokes, in order; each stops at its end point. All have the same form.
    hold_time : float
        Time the hand keeps holding the end point after the last stroke, s.
    meta : dict
        Free-form provenance (how the path was found, its robustness figures).
    """

    strokes: tuple
    hold_time: float = 1.0
    meta: dict = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        try:
            strokes = np.asarray(self.strokes, dtype=float)
        except (TypeError, ValueError) as error:
            raise ValueError(f"strokes must be a list of [duration, dy, dz] or [duration, dx, dy, dz]: "
                             f"{error}") from None
        if strokes.ndim != 2 or strokes.shape[1] not in (3, 4) or len(strokes) == 0:
            raise ValueError(f"strokes must be a non-empty list of [duration, dy, dz] or [duration, dx, dy, "
                             f"dz], got shape {strokes.shape}")
        if not np.all(np.isfinite(strokes)):
            raise ValueError("strokes contain NaN or inf")
        if np.any(strokes[:, 0] <= 0):
            raise ValueError(f"stroke durations must be positive, got {strokes[:, 0].tolist()}")
        if not (np.isfinite(self.hold_time) and self.hold_time >= 0):
            raise ValueError(f"hold_time must be finite and >= 0, got {self.hold_time}")
        if not isinstance(self.meta, dict):
            raise ValueError(f"meta must be a mapping, got {type(self.meta).__name__}")
        object.__setattr__(self, "strokes", tuple(tuple(float(v) for v in s) for s in strokes))
        object.__setattr__(self, "hold_time", float(self.hold_time))
        # stroke start times and via points, derived once (the dataclass is frozen)
        object.__setattr__(self, "_starts", np.concatenate(([0.0], np.cumsum(strokes[:, 0]))))
        object.__setattr__(self, "_via", np.vstack((np.zeros(strokes.shape[1] - 1),
                                                    np.cumsum(strokes[:, 1:], 0))))

    @property
    def axes(self) -> tuple[int, ...]:
        """The world axes the strokes move along: (1, 2) for y-z strokes, (0, 1, 2) in free space."""
        return (1, 2) if len(self.strokes[0]) == 3 else (0, 1, 2)

    @property
    def stroke_time(self) -> float:
        """Duration of the strokes alone, s."""
        return float(self._starts[-1])

    @property
    def duration(self) -> float:
        """Strokes plus hold, s."""
        return self.stroke_time + self.hold_time

    @property
    def end_offset(self) -> np.ndarray:
        """The end point's offset from the start point along :attr:`axes`, m."""
        return self._via[-1].copy()

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Offset from the start point along :attr:`axes` and its rate at time ``t`` after the start.

        Before 0 the reference rests at the start, after the last stroke at the end point.
        """
        t = float(t)
        if not np.isfinite(t):
            raise ValueError(f"t must be finite, got {t}")
        k = int(np.searchsorted(self._starts, t, side="right")) - 1
        n = len(self.axes)
        if k < 0:
            return np.zeros(n), np.zeros(n)
        if k >= len(self.strokes):
            return self._via[-1].copy(), np.zeros(n)
        duration = self.strokes[k][0]
        delta = self._via[k + 1] - self._via[k]
        s, ds, _ = minimum_jerk_profile((t - self._starts[k]) / duration)
        return self._via[k] + s * delta, (ds / duration) * delta

    def sample(self, times: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`reference` at each of ``times``: offsets and rates, (n, len(axes)) each."""
        rows = [self.reference(t) for t in np.asarray(times, dtype=float).ravel()]
        return np.array([r[0] for r in rows]), np.array([r[1] for r in rows])

    def to_dict(self) -> dict:
        return {"strokes": [list(s) for s in self.strokes], "hold_time": self.hold_time,
                "meta": self.meta}

    @classmethod
    def from_dict(cls, values: object) -> TeacherPath:
        if not isinstance(values, dict) or "strokes" not in values:
            raise ValueError("a teacher path needs a mapping with a 'strokes' key")
        unknown = set(values) - {"strokes", "hold_time", "meta"}
        if unknown:
            raise ValueError(f"unknown teacher path keys: {sorted(unknown)}")
        return cls(strokes=values["strokes"], hold_time=values.get("hold_time", 1.0),
                   meta=dict(values.get("meta") or {}))

    def save(self, path: str | os.PathLike) -> None:
        """Write YAML: strokes (list of [duration, dy, dz] or [duration, dx, dy, dz]), hold_time, meta."""
        Path(path).write_text(yaml.safe_dump(self.to_dict(), sort_keys=False))

    @classmethod
    def load(cls, path: str | os.PathLike) -> TeacherPath:
        """Read the YAML written by :meth:`save`; ValueError on a malformed file."""
        try:
            values = yaml.safe_load(Path(path).read_text())
        except yaml.YAMLError as error:
            raise ValueError(f"{path}: not valid YAML: {error}") from None
        try:
            return cls.from_dict(values)
        except ValueError as error:
            raise ValueError(f"{path}: {error}") from None


@dataclass
class HandModel:
    """Spring-damper hand with a delayed corrective loop and band-limited tremor (module docstring).

    Attributes
    ----------
    stiffness : float
        K, intrinsic stiffness (no delay), N/m.
    damping : float
        D, intrinsic damping (no delay), N s/m.
    tremor_std : float
        Stationary std of the tremor force per axis of the path (y, z; or x, y, z), N.
    tremor_bandwidth : float
        f_c: the corner frequency of the tremor's low-pass (``tremor_frequency`` 0), else the
        half width of its band around ``tremor_frequency``, Hz.
    tremor_frequency : float
        f_0, centre of the tremor's band, Hz; 0 = a low-pass.
    feedback_stiffness : float
        K_f, stiffness of the corrective loop that acts on the delayed error, N/m; 0 = none.
    feedback_delay : float
        tau, the corrective loop's delay from sensing the error to the force, s.
    seed : int or None
        Seed of the tremor; the same seed and calls give the same forces.
    """

    stiffness: float = 2000.0
    damping: float = 100.0
    tremor_std: float = 0.7
    tremor_bandwidth: float = 10.0
    tremor_frequency: float = 0.0
    feedback_stiffness: float = 0.0
    feedback_delay: float = 0.0
    seed: int | None = 0

    def __post_init__(self) -> None:
        for name in ("stiffness", "damping", "tremor_std", "tremor_bandwidth", "tremor_frequency",
                     "feedback_stiffness", "feedback_delay"):
            value = getattr(self, name)
            try:
                number = float(value)
            except (TypeError, ValueError):
                number = np.nan
            if not (np.isfinite(number) and number >= 0):
                raise ValueError(f"HandModel.{name} must be a finite number >= 0, got {value!r}")
            setattr(self, name, number)
        if self.tremor_bandwidth <= 0:
            raise ValueError("HandModel.tremor_bandwidth must be positive")
        self._path: TeacherPath | None = None

    @classmethod
    def from_dict(cls, values: dict) -> HandModel:
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = set(values) - known
        if unknown:
            raise ValueError(f"unknown HandModel keys: {sorted(unknown)}")
        return cls(**values)

    def reset(self, start_position: ArrayLike, t0: float, path: TeacherPath) -> None:
        """Start following ``path`` from ``start_position`` (3,) at time ``t0``; restart tremor."""
        start = np.asarray(start_position, dtype=float)
        if start.shape != (3,) or not np.all(np.isfinite(start)):
            raise ValueError(f"start_position must be 3 finite values, got {start_position!r}")
        if not isinstance(path, TeacherPath):
            raise ValueError(f"path must be a TeacherPath, got {type(path).__name__}")
        self._path = path
        self._start = start.copy()
        self._t0 = float(t0)
        self._rng = np.random.default_rng(self.seed)
        # the quadrature's own stream: the in-phase force draws the same numbers for any f_0
        self._quadrature_rng = np.random.default_rng(None if self.seed is None else [self.seed, 1])
        n = len(path.axes)  # a y-z path draws the numbers it always drew
        self._tremor = self._rng.normal(0.0, self.tremor_std, n)  # stationary from the start
        self._quadrature = self._quadrature_rng.normal(0.0, self.tremor_std, n)
        self._previous: tuple[float, np.ndarray] | None = None
        self._velocity = np.zeros(3)  # measured, by finite differences between calls
        self._errors: list[tuple[float, np.ndarray]] = []  # (t, e) the corrective loop still needs

    def target(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Where the hand aims at time ``t``: position (3,) and velocity (3,); an axis the path does
        not move stays at the start."""
        if self._path is None:
            raise ValueError("HandModel.reset(start_position, t0, path) must be called first")
        offset, rate = self._path.reference(t - self._t0)
        position, velocity = self._start.copy(), np.zeros(3)
        axes = list(self._path.axes)
        position[axes] += offset
        velocity[axes] = rate
        return position, velocity

    def wrench(self, t: float, measured_position: ArrayLike) -> np.ndarray:
        """Force/torque (6,) the hand applies to the TCP at time ``t`` (world axes, N and Nm)."""
        p = np.asarray(measured_position, dtype=float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ValueError(f"measured_position must be 3 finite values, got {measured_position!r}")
        position, velocity = self.target(t)
        dt = np.inf if self._previous is None else t - self._previous[0]
        if 0 < dt < np.inf:  # a repeated time stamp keeps the last velocity and tremor
            self._velocity = (p - self._previous[1]) / dt
            self._step_tremor(dt)
        if dt > 0:
            self._previous = (float(t), p.copy())
        force = self.stiffness * (position - p) + self.damping * (velocity - self._velocity)
        if self.feedback_stiffness > 0:
            force = force + self.feedback_stiffness * self._delayed_error(t, position - p, dt > 0)
        wrench = np.zeros(6)
        axes = list(self._path.axes)
        wrench[axes] = force[axes] + self._tremor
        return wrench

    def _step_tremor(self, dt: float) -> None:
        """Advance the band-limited tremor by ``dt`` (exact discretisation, module docstring)."""
        a = np.exp(-2.0 * np.pi * self.tremor_bandwidth * dt)
        turn = 2.0 * np.pi * self.tremor_frequency * dt
        c, s = np.cos(turn), np.sin(turn)
        f, g = self._tremor, self._quadrature
        kick = self.tremor_std * np.sqrt(1.0 - a * a)
        n = len(f)
        self._tremor = a * (c * f - s * g) + kick * self._rng.standard_normal(n)
        self._quadrature = a * (s * f + c * g) + kick * self._quadrature_rng.standard_normal(n)

    def _delayed_error(self, t: float, error: np.ndarray, new_stamp: bool) -> np.ndarray:
        """The error e(t - tau), linear between the calls' errors; the first error before them."""
        if new_stamp:
            self._errors.append((float(t), error.copy()))
        when = t - self.feedback_delay
        while len(self._errors) > 1 and self._errors[1][0] <= when:  # keep one sample at or before it
            self._errors.pop(0)
        (t0, e0), later = self._errors[0], self._errors[1:]
        if when <= t0 or not later:
            return e0.copy()
        t1, e1 = later[0]
        return e0 + (when - t0) / (t1 - t0) * (e1 - e0)


@dataclass(frozen=True)
class TeachingResult:
    """One simulated demonstration, one row per FRI cycle (the recorder's 100 Hz samples).

    Row 0 is the state when the hand starts; the arrays are in the world (= robot base) frame.
    ``hand_wrenches[k]`` acted during the cycle after row ``k`` (zero in the last row).
    ``ball_relative_to_rim`` (ball centre minus rim centre) is ground truth, for evaluation only.
    """

    times: np.ndarray
    positions: np.ndarray
    quaternions_xyzw: np.ndarray
    reference_positions: np.ndarray
    hand_wrenches: np.ndarray
    ball_relative_to_rim: np.ndarray
    crossing: RimCrossing | None
    ball_in_cup: bool
    peak_joint_speed_ratio: np.ndarray
    safety_stop: str | None
    peak_joint_position_ratio: np.ndarray

    @property
    def following_error(self) -> np.ndarray:
        """Measured minus the hand's reference TCP position per cycle, (n, 3) m."""
        return self.positions - self.reference_positions


def demonstrate(sim: BallInCupSim, path: TeacherPath, hand: HandModel, *,
                settle_time: float = 1.0) -> TeachingResult:
    """Perform one kinesthetic demonstration: start pose, teaching mode, the hand moves the arm.

    Runs ``path.duration + settle_time`` of FRI cycles without commands (FRI monitor mode, as
    during recording), the hand's wrench recomputed every cycle from the measured TCP position.
    Stops early at a safety stop. The sim is left in execution mode.
    """
    if not (np.isfinite(settle_time) and settle_time >= 0):
        raise ValueError(f"settle_time must be finite and >= 0, got {settle_time}")
    sim.move_to_start()
    sim.reset_ball()
    sim.set_mode("teaching")
    sim.safety.reset_peaks()
    m = sim.cycle()
    hand.reset(m.tcp_position, m.time, path)
    cycles = round((path.duration + settle_time) / sim.config.cycle_time)
    rows, wrenches, targets, ball = [], [], [], []
    for k in range(cycles + 1):
        truth = sim.ground_truth()
        rows.append(m)
        targets.append(hand.target(m.time)[0])
        ball.append(truth.ball_position - truth.rim_centre)
        if k == cycles or m.safety_stop is not None:
            wrenches.append(np.zeros(6))
            break
        wrench = hand.wrench(m.time, m.tcp_position)
        wrenches.append(wrench)
        m = sim.cycle(hand_wrench=wrench)
    truth = sim.ground_truth()
    sim.set_mode("execution")
    return TeachingResult(
        times=np.array([r.time for r in rows]),
        positions=np.array([r.tcp_position for r in rows]),
        quaternions_xyzw=np.array([r.tcp_quaternion_xyzw for r in rows]),
        reference_positions=np.array(targets),
        hand_wrenches=np.array(wrenches),
        ball_relative_to_rim=np.array(ball),
        crossing=truth.crossing,
        ball_in_cup=truth.ball_settled_in_cup,
        peak_joint_speed_ratio=sim.safety.peak_velocity_ratio.copy(),
        safety_stop=sim.safety.stop_reason,
        peak_joint_position_ratio=sim.safety.peak_position_ratio.copy(),
    )
