"""Pre-flight check of a rollout against the KRC's limits, before the robot moves (issue 16).

The thesis' exploration is meant to be *safe* (section 6.2: correlated noise so that the robot is
not damaged), yet a sampled θ + ε can still drive a joint past its rated speed, and a KRC safety
stop costs a rollout (reward 0) and, on the real LWR4+, an operator. Before a rollout is executed,
:class:`PreflightCheck` predicts its peak joint speeds, commanded torques and joint positions and,
if they are over ``limit`` (a fraction of the rated speeds and torques and of the software position
limits), scales the perturbation back until they are not. The position margin matters as much as
the others: a search that stops at the twin's limit switch puts the sample right at it, and an
arm that deviates from the twin goes past it (case A realistic at 043729b: a6, seeds 1 and 3).

Predictor: a digital twin
-------------------------
:class:`ArmTwin` runs the commanded path on the *nominal* arm model in process: the same MuJoCo
arm, the KRC's Cartesian impedance law at 1 kHz and its saturation
(:mod:`bic_ros.kuka_fri_sim.impedance`, :mod:`~bic_ros.kuka_fri_sim.krc_safety`), started at rest
at the start pose, with the ball and string cut loose from the cup (arm only: a 10.3 g ball on
a 15 kg arm; what leaving it out costs is measured, ``docs/results/safety/``). It calls no
``/sim/*`` service and reads nothing of the running plant, so it would guard a real robot as well:
its model error is then the plant's deviation from the nominal model, which ``limit`` must cover.

Policy for an unsafe sample: scale the perturbation back
---------------------------------------------------------
Given the sampled ε with θ + ε predicted over ``limit``, the executed parameters are
x(s) = a + s (θ + ε − a) for the largest s found in [0, 1] whose prediction is within the limit,
with the anchor a = θ (a plain scaling of ε), or a = θ₀ if θ itself is over the limit (a θ
updated from safe samples need not be safe; θ₀ is checked when the trial is set up). The
commanded path is affine in θ (the DMP's forcing term is linear in its weights), so a commanded
joint speed is close to affine in s and its peak over the rollout, a maximum of absolute values
of affine functions, is convex in s: p(s) <= (1 - s) p(0) + s p(1). The secant (chord) root
s = (limit − p(0)) / (p(1) − p(0)) lands inside the limit where p is convex; the twin checks it.
Near the rated speed the KRC's velocity brake bends the executed peak the other way (concave:
measured on seed 1, A7 0.938 → 1.004 from s = 0 to 1, 0.957 at s = 0.2), where a chord root
lands outside; the search then keeps a bracket [safe, unsafe] of s and bisects it after every
failed chord step, and while the unsafe end is a predicted KRC stop (no peak to draw a chord
to), until a safe s lies within :data:`SCALE_TOLERANCE` of the limit (at most
``max_checks`` twin runs; none safe: x = a).

What it does to the exploration distribution and to PoWER: the executed ε' = x(s) − θ is the
sampled Gaussian ε where it is safe and a shrunk copy of it (same direction) where it is not, so
the executed distribution is the Gaussian with its unsafe tail pulled inside the safe set (no
sample is discarded, the RNG draws exactly as without the check: same seed, same ε). PoWER's
update (eq 22 with the "j best" importance sampler) is a reward-weighted mean of the *executed*
offsets θ_h − θ_k; it needs no likelihood of the sampling distribution, so it stays a correct
EM step when it is told ε' instead of ε (the session tells the search the executed ε', and the
journal records it in ``noise``, the sampled ε in ``preflight.sampled_noise``). Rejecting and
resampling would instead draw from the Gaussian truncated to the safe set, which needs a second
draw per rejection from the search's RNG and, for the update, the same reasoning; scaling keeps
one draw per rollout and its direction, and was chosen for that (measurements in
``docs/results/safety/README.md``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from bic_ros.kuka_fri_sim import BallInCupSim, SimConfig, execute_trajectory
from bic_ros.kuka_fri_sim.model import BALL_BODY, JOINT_NAMES, STRING_TENDON

#: A scaled sample whose predicted peak is this close below the limit is taken (fraction of rated).
SCALE_TOLERANCE = 0.005

PathOf = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
"""θ → the commanded path (positions (n, 3), quaternions x, y, z, w (n, 4)), one pose per cycle."""


class UnsafePolicy(ValueError):
    """The policy to start from is predicted over the KRC's limits: nothing may move."""


@dataclass(frozen=True)
class PeakRatios:
    """Predicted peaks of one rollout per joint: |q̇| / rated speed, |τ_cmd| / rated torque and
    |q| / software position limit (the KRC's limit switch, 0.5° inside the range)."""

    speed: np.ndarray
    torque: np.ndarray
    stop: str | None  # the safety stop the twin's KRC raised, if any
    position: np.ndarray

    @property
    def worst(self) -> float:
        """The largest of all 21 ratios (inf if the twin's KRC stopped the arm)."""
        if self.stop:
            return float("inf")
        return float(max(self.speed.max(), self.torque.max(), self.position.max()))

    def binding(self) -> str:
        """The joint and quantity that binds, e.g. ``a4 at 112 % of its rated speed``."""
        if self.stop:
            return f"the KRC would stop the arm ({self.stop})"
        ratios = {"rated speed": self.speed, "rated torque": self.torque, "software limit": self.position}
        what, values = max(ratios.items(), key=lambda item: item[1].max())  # ties: the first named
        joint = int(np.argmax(values))
        return f"{JOINT_NAMES[joint]} at {values[joint]:.0%} of its {what}"


class ArmTwin:
    """The nominal arm with its KRC controller, run open loop on a commanded path (see module docstring).

    Parameters
    ----------
    config : SimConfig, optional
        The nominal arm and controller (default: :class:`SimConfig`'s ideal values); the camera
        is always off.
    """

    def __init__(self, config: SimConfig | None = None) -> None:
        config = config or SimConfig()
        self.config = SimConfig(**{**config.__dict__, "camera_enabled": False, "ball_position_noise": 0.0})
        self.sim = BallInCupSim(self.config)
        _cut_ball_loose(self.sim.model)
        self.cycle_time = self.config.cycle_time

    def predict(self, positions: np.ndarray, quaternions_xyzw: np.ndarray) -> PeakRatios:
        """Peak ratios of the path run from rest at the start pose (FRI handshake on its first pose).

        A path the twin's KRC stops ends at the stop: a stop is a verdict (:attr:`PeakRatios.worst`
        is inf), and its peaks, up to the stop, are never an executed sample's prediction.
        """
        self.sim.reset(self.config.seed)
        result = execute_trajectory(self.sim, positions, quaternions_xyzw, hold_time=0.0,
                                    until_safety_stop=True)
        return PeakRatios(result.peak_joint_speed_ratio, result.peak_joint_torque_ratio, result.safety_stop,
                          result.peak_joint_position_ratio)

    def close(self) -> None:
        self.sim.close()


def _cut_ball_loose(model: mujoco.MjModel) -> None:
    """Arm only: no string force, no ball contact, the ball floating where it is."""
    model.tendon_limited[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, STRING_TENDON)] = 0
    ball = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, BALL_BODY)
    model.body_gravcomp[ball] = 1.0
    model.geom_conaffinity[model.body_geomadr[ball]] = 0


@dataclass(frozen=True)
class SafeSample:
    """What the check made of a sampled ε: the executed ε' and how it was found."""

    noise: np.ndarray  # executed ε' = x(s) − θ
    scale: float  # s
    anchor: str  # "theta" or "theta0"
    predicted: PeakRatios
    checks: int  # twin runs made for this rollout (a θ or θ₀ already predicted is not run again)

    def record(self, sampled: np.ndarray) -> dict:
        """The journal's ``preflight`` field of the rollout."""
        return {"predicted_speed_ratio": self.predicted.speed.tolist(),
                "predicted_torque_ratio": self.predicted.torque.tolist(),
                "predicted_position_ratio": self.predicted.position.tolist(),
                "predicted_stop": self.predicted.stop,
                "scale": self.scale, "anchor": self.anchor, "checks": self.checks,
                "sampled_noise": None if self.scale == 1.0 else np.asarray(sampled).tolist()}


class PreflightCheck:
    """Keeps every executed rollout predicted within ``limit`` × the KRC's rated limits.

    Parameters
    ----------
    twin : ArmTwin
        The predictor.
    theta0 : array
        θ₀, the demonstration's parameters: the anchor of last resort.
    path_of : callable θ → (positions, quaternions)
        The commanded path of parameters θ (:func:`~bic_ros.learning.session.held_path`).
    limit : float
        Largest predicted peak ratio accepted (rated = 1).
    max_checks : int
        Twin runs per rollout in the scale search before the anchor itself is executed.
    """

    def __init__(self, twin: ArmTwin, theta0: np.ndarray, path_of: PathOf, limit: float = 0.98,
                 max_checks: int = 6) -> None:
        if not 0 < limit or max_checks < 1:
            raise ValueError(f"limit must be > 0 and max_checks >= 1, got {limit}, {max_checks}")
        self.twin, self.path_of, self.limit, self.max_checks = twin, path_of, float(limit), int(max_checks)
        self.theta0 = np.asarray(theta0, dtype=float)
        self._cache: dict[bytes, PeakRatios] = {}
        self.twin_runs = 0

    @property
    def cycle_time(self) -> float:
        return self.twin.cycle_time

    def predict(self, params: np.ndarray) -> PeakRatios:
        """The twin's peaks of parameters ``params``; θ and θ₀, asked again and again, are cached."""
        key = np.asarray(params, dtype=float).tobytes()
        if key not in self._cache:
            if len(self._cache) > 4:
                self._cache.pop(next(iter(self._cache)))
            self._cache[key] = self._run(params)
        return self._cache[key]

    def _run(self, params: np.ndarray) -> PeakRatios:
        self.twin_runs += 1
        return self.twin.predict(*self.path_of(np.asarray(params, dtype=float)))

    def check_theta0(self) -> PeakRatios:
        """θ₀'s peaks; :class:`UnsafePolicy` (one line naming the joint and ratio) if over the limit."""
        peaks = self.predict(self.theta0)
        if peaks.worst > self.limit:
            raise UnsafePolicy(f"the policy of the demonstration (theta0) is predicted over the KRC limits: "
                               f"{peaks.binding()} (the pre-flight check allows {self.limit:.0%}); "
                               f"nothing was moved")
        return peaks

    def make_safe(self, theta: np.ndarray, noise: np.ndarray) -> SafeSample:
        """The executed ε' for θ + ``noise`` (see the module docstring)."""
        theta, noise = np.asarray(theta, dtype=float), np.asarray(noise, dtype=float)
        runs = self.twin_runs
        target = theta + noise
        far = self.predict(target)
        if far.worst <= self.limit:
            return SafeSample(noise, 1.0, "theta", far, self.twin_runs - runs)
        anchor_name, anchor = "theta", theta
        near = self.predict(theta)
        if near.worst > self.limit:
            anchor_name, anchor, near = "theta0", self.theta0, self.check_theta0()
        scale, peaks = self._scale_search(anchor, near, target, far)
        return SafeSample(anchor + scale * (target - anchor) - theta, scale, anchor_name, peaks,
                          self.twin_runs - runs)

    def _scale_search(self, anchor: np.ndarray, near: PeakRatios, target: np.ndarray, far: PeakRatios
                      ) -> tuple[float, PeakRatios]:
        """Largest s found with x(s) = anchor + s (target − anchor) within the limit, and its peaks.

        A bracket [lo safe, hi unsafe] of s, narrowed by the secant (chord) root, or by bisection
        after a chord root that failed (where the peak is concave); it stops at a safe s whose peak
        is within :data:`SCALE_TOLERANCE` of the limit, or after ``max_checks`` twin runs.
        """
        aim = self.limit * (1 - 1e-6)  # a millionth below: rounding must not put an affine peak outside
        lo, p_lo, hi, p_hi = 0.0, near.worst, 1.0, far.worst
        best, failed = (0.0, near), False
        for _ in range(self.max_checks):
            # a stop (inf) has no peak to draw a chord to: a capped stand-in gave steps of a few
            # thousandths that all passed, s ~ 0.001 where a third of the sample was safe
            chord = not failed and math.isfinite(p_hi)
            s = lo + (hi - lo) * (aim - p_lo) / (p_hi - p_lo) if chord else 0.5 * (lo + hi)
            peaks = self._run(anchor + s * (target - anchor))
            failed = peaks.worst > self.limit
            if failed:
                hi, p_hi = s, peaks.worst
                continue
            lo, p_lo, best = s, peaks.worst, (s, peaks)
            if self.limit - peaks.worst <= SCALE_TOLERANCE:
                break
        return best
