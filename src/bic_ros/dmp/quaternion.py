r"""Orientation DMPs: the thesis' four component DMPs and a unit-quaternion DMP.

The thesis encodes orientation as four independent DMPs, one per quaternion component
(:func:`fit_component_dmp` with :func:`orientation_from_components`); the replayed components
are renormalised, which keeps unit norm but not the DMP's convergence properties on the sphere.
:class:`QuaternionDMP` is the formulation of Ude et al. (2014), which replays unit quaternions by
construction:

.. math::
    \tau \dot\eta = \alpha_z (\beta_z\, 2\log(g \otimes \bar q) - \eta) + f(x), \qquad
    \tau \dot q = \tfrac12\, \eta \otimes q,

with :math:`\eta = \tau\omega`, the canonical system and kernels of the discrete DMP, and
:math:`f = \varphi(x) w \cdot a`, :math:`a = 2\log(g \otimes \bar q_0)` per axis (``"amplitude"``,
where that is not ~0) or 1. Learning uses eq 12 with :math:`g - y` replaced by the orientation
error :math:`2\log(g \otimes \bar q)`.

Quaternions are (x, y, z, w); angular velocities are in the fixed frame.

References
----------
.. [1] A. Ude, B. Nemec, T. Petric, J. Morimoto, "Orientation in Cartesian space dynamic movement
   primitives", IEEE ICRA 2014, pp. 2997-3004.
"""

from dataclasses import dataclass
from typing import Any, NamedTuple, Self

import numpy as np
from numpy.typing import ArrayLike

from bic_ros.dmp import _checks, rotations
from bic_ros.dmp.base import MovementPrimitive
from bic_ros.dmp.canonical import phase
from bic_ros.dmp.demonstration import Demonstration, MovementTiming, movement_timing
from bic_ros.dmp.discrete import DiscreteClock, DiscreteDMP
from bic_ros.dmp.forcing import DEFAULT_WIDTH_SCALE, amplitude_scaled, forcing_scale
from bic_ros.dmp.integrators import substep_count
from bic_ros.dmp.transformation import Kinematics, Trajectory

DEFAULT_SUBSTEP = 2e-3
"""Largest integration step of :class:`QuaternionDMP` [s]. The method is second order (see
``_advance``): for the spring alone (τ = 1 s, a 1.2 rad turn) the error is 5e-5 rad at 2 ms and
a quarter of that per halving of the step."""


class OrientationTrajectory(NamedTuple):
    """A replayed orientation: times (T,) [s], unit quaternions (T, 4) as (x, y, z, w), angular
    velocity and acceleration (T, 3) in the fixed frame."""

    t: np.ndarray
    q: np.ndarray
    omega: np.ndarray
    omega_dot: np.ndarray


def fit_component_dmp(t: ArrayLike, q: ArrayLike, **options: Any) -> DiscreteDMP:
    """The thesis' orientation encoding: one discrete DMP per quaternion component.

    Parameters
    ----------
    t : array_like, shape (P,)
    q : array_like, shape (P, 4)
        Demonstrated orientations (x, y, z, w); normalised and made sign-continuous first.
    **options
        Constructor arguments of :class:`~bic_ros.dmp.DiscreteDMP` (except ``n_dofs``).

    Returns
    -------
    DiscreteDMP
        A fitted 4-DoF DMP; convert its rollouts with :func:`orientation_from_components`.
    """
    q = rotations.make_continuous(rotations.normalize(_checks.finite_array(q, "q", (None, 4)), "q"))
    return DiscreteDMP(4, **options).fit(t, q)


def orientation_from_components(trajectory: Trajectory) -> OrientationTrajectory:
    """Renormalise a 4-component rollout to unit quaternions with their angular motion.

    Parameters
    ----------
    trajectory : bic_ros.dmp.Trajectory
        Rollout of a DMP from :func:`fit_component_dmp`.

    Returns
    -------
    OrientationTrajectory
    """
    q, qd, qdd = trajectory.y, trajectory.yd, trajectory.ydd
    return OrientationTrajectory(
        trajectory.t,
        rotations.normalize(q, "trajectory.y"),
        rotations.angular_velocity(q, qd),
        rotations.angular_acceleration(q, qd, qdd),
    )


@dataclass
class _Run:
    """Parameters and state of one replay."""

    tau: float
    q0: np.ndarray
    goal: np.ndarray
    scale: np.ndarray
    weights: np.ndarray
    max_substep: float
    q: np.ndarray
    eta: np.ndarray  # tau * omega
    t: float = 0.0


class QuaternionDMP(DiscreteClock, MovementPrimitive):
    """Unit-quaternion DMP of Ude et al. (2014), sharing the discrete DMP's canonical system.

    Parameters
    ----------
    n_kernels, alpha_z, beta_z, alpha_x, width_scale, scaling
        As for :class:`~bic_ros.dmp.DiscreteDMP`; the forcing term has three DoFs (axes).

    Attributes
    ----------
    timing : MovementTiming or None
        As :attr:`DiscreteDMP.timing`, detected on the angular speed.
    """

    def __init__(self, n_kernels: int = 55, alpha_z: float = 25.0, beta_z: float | None = None,
                 alpha_x: float | None = None, width_scale: float = DEFAULT_WIDTH_SCALE,
                 scaling: str = "amplitude") -> None:
        super().__init__(self._discrete_forcing(3, n_kernels, alpha_x, width_scale, scaling), alpha_z, beta_z)
        self._q0 = np.array([0.0, 0.0, 0.0, 1.0])
        self._goal = self._q0.copy()
        self._stream = None

    @property
    def q0(self) -> np.ndarray:
        """Start orientation, unit quaternion (x, y, z, w); settable (normalised)."""
        return self._q0.copy()

    @q0.setter
    def q0(self, value: ArrayLike) -> None:
        self._q0 = rotations.normalize(_checks.finite_array(value, "q0", (4,)), "q0")

    @property
    def goal(self) -> np.ndarray:
        """Goal orientation, unit quaternion (x, y, z, w); settable (normalised)."""
        return self._goal.copy()

    @goal.setter
    def goal(self, value: ArrayLike) -> None:
        self._goal = rotations.normalize(_checks.finite_array(value, "goal", (4,)), "goal")

    def fit(self, t: ArrayLike, q: ArrayLike, speed_threshold: float | None = 0.02, tau_factor: float = 1.05,
            timing: MovementTiming | None = None) -> Self:
        """Learn τ, q0, g and the weights from demonstrated orientations.

        As :meth:`DiscreteDMP.fit`, with the angular speed locating the movement. Angular
        velocity and acceleration come from the quaternion components' quintic spline.

        Parameters
        ----------
        t : array_like, shape (P,)
        q : array_like, shape (P, 4)
            Orientations (x, y, z, w); normalised and made sign-continuous first.
        speed_threshold, tau_factor, timing
            As for :meth:`DiscreteDMP.fit`.

        Returns
        -------
        QuaternionDMP
            ``self``.
        """
        q = rotations.make_continuous(rotations.normalize(_checks.finite_array(q, "q", (None, 4)), "q"))
        demo = Demonstration(t, q, 4)
        if timing is None:
            demo.require_motion()
            speed = np.linalg.norm(rotations.angular_velocity(demo.y, demo.derivative(demo.t, 1)), axis=1)
            timing = movement_timing(demo.t, speed, speed_threshold, tau_factor)
        timing, samples, end = demo.movement_samples(timing)
        self.tau = timing.tau
        self.q0 = demo.derivative([timing.start], 0)[0]
        self.goal = demo.derivative([end], 0)[0]
        q_s, qd_s, qdd_s = (demo.derivative(samples, order) for order in range(3))
        omega = rotations.angular_velocity(q_s, qd_s)
        omega_dot = rotations.angular_acceleration(q_s, qd_s, qdd_s)
        error = self._error(self._goal, rotations.normalize(q_s))
        excursion = np.ptp(self._error(self._goal, demo.y), axis=0)
        self._scaled = amplitude_scaled(self.scaling, self._error(self._goal, self._q0), excursion)
        target = self.tau**2 * omega_dot - self.alpha_z * (self.beta_z * error - self.tau * omega)
        x = phase(samples - timing.start, self.tau, self.alpha_x)
        self.forcing.fit(x, self._scale(self._q0, self._goal), target)
        self.timing = timing
        return self

    @staticmethod
    def _error(goal: ArrayLike, q: ArrayLike) -> np.ndarray:
        """Orientation error 2 log(g ⊗ q̄) (rotation vector taking q to g)."""
        return rotations.to_rotation_vector(rotations.multiply(goal, rotations.conjugate(q)))

    def _scale(self, q0: np.ndarray, goal: np.ndarray) -> np.ndarray:
        return forcing_scale(self._scaled, self._error(goal, q0))

    def _start_run(self, tau: float | None, q0: ArrayLike | None, goal: ArrayLike | None,
                   weights: ArrayLike | None, max_substep: float | None) -> _Run:
        tau = self.tau if tau is None else _checks.positive(tau, "tau")
        q0 = self._q0 if q0 is None else rotations.normalize(_checks.finite_array(q0, "q0", (4,)), "q0")
        if goal is None:
            goal = self._goal
        else:
            goal = rotations.normalize(_checks.finite_array(goal, "goal", (4,)), "goal")
        return _Run(
            tau=tau,
            q0=q0,
            goal=goal,
            scale=self._scale(q0, goal),
            weights=self.forcing.weights if weights is None else self.forcing.check_weights(weights),
            max_substep=(DEFAULT_SUBSTEP if max_substep is None
                         else _checks.positive(max_substep, "max_substep")),
            q=q0,
            eta=np.zeros(3),
        )

    def _eta_rate(self, run: _Run, q: np.ndarray, eta: np.ndarray, forcing: np.ndarray) -> np.ndarray:
        return (self.alpha_z * (self.beta_z * self._error(run.goal, q) - eta) + forcing) / run.tau

    def _advance(self, run: _Run, n_substeps: int, h: float,
                 record_every: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Integrate ``n_substeps`` steps of size ``h``; return (q, eta, forcing) every
        ``record_every`` substeps, starting with the current state.

        Explicit midpoint rule on the rotation group (Runge-Kutta-Munthe-Kaas of order 2; the
        dexp correction only enters at third order): a half step gives the midpoint velocity,
        and the full step rotates with it through the exponential map, so q stays a unit
        quaternion.
        """
        times = run.t + 0.5 * h * np.arange(2 * n_substeps + 1)
        forcing = self.forcing(self._phase(times, run.tau), run.scale, run.weights)
        q, eta = run.q, run.eta
        recorded = [(q, eta)]
        for k in range(n_substeps):
            eta_mid = eta + 0.5 * h * self._eta_rate(run, q, eta, forcing[2 * k])
            q_mid = rotations.multiply(rotations.from_rotation_vector(0.5 * h / run.tau * eta_mid), q)
            eta = eta + h * self._eta_rate(run, q_mid, eta_mid, forcing[2 * k + 1])
            q = rotations.multiply(rotations.from_rotation_vector(h / run.tau * eta_mid), q)
            if (k + 1) % record_every == 0:
                recorded.append((q, eta))
        q_rec, eta_rec = (np.array(values) for values in zip(*recorded, strict=True))
        return q_rec, eta_rec, forcing[:: 2 * record_every]

    def _outputs(self, run: _Run, q: np.ndarray, eta: np.ndarray, forcing: np.ndarray) -> Kinematics:
        omega_dot = self._eta_rate(run, q, eta, forcing) / run.tau
        return q, eta / run.tau, omega_dot

    def rollout(self, dt: float, duration: float | None = None, tau: float | None = None,
                q0: ArrayLike | None = None, goal: ArrayLike | None = None, weights: ArrayLike | None = None,
                max_substep: float | None = None) -> OrientationTrajectory:
        """Replay the orientation movement, starting at rest.

        Parameters
        ----------
        dt : float
            Output sample time [s]; the integration substep is independent of it.
        duration : float, optional
            Replay length [s], default τ.
        tau, q0, goal, weights : optional
            Override the learned values for this replay (weights (3, n_kernels) or flat).
        max_substep : float, optional
            Largest integration step [s], default :data:`DEFAULT_SUBSTEP`.

        Returns
        -------
        OrientationTrajectory
        """
        run = self._start_run(tau, q0, goal, weights, max_substep)
        dt = _checks.positive(dt, "dt")
        duration = run.tau if duration is None else _checks.positive(duration, "duration")
        n_samples = int(np.floor(duration / dt + 1e-9)) + 1
        n_sub = substep_count(dt, run.max_substep)
        q, eta, forcing = self._advance(run, (n_samples - 1) * n_sub, dt / n_sub, record_every=n_sub)
        return OrientationTrajectory(dt * np.arange(n_samples), *self._outputs(run, q, eta, forcing))

    def reset(self, q0: ArrayLike | None = None, goal: ArrayLike | None = None, tau: float | None = None,
              weights: ArrayLike | None = None, max_substep: float | None = None) -> Kinematics:
        """Start streaming with :meth:`step`; arguments as in :meth:`rollout`.

        Returns
        -------
        tuple of numpy.ndarray
            Orientation, angular velocity and angular acceleration at t = 0.
        """
        run = self._start_run(tau, q0, goal, weights, max_substep)
        self._stream = run
        forcing = self.forcing(self._phase([0.0], run.tau), run.scale, run.weights)[0]
        return self._outputs(run, run.q, run.eta, forcing)

    def step(self, dt: float, goal: ArrayLike | None = None) -> Kinematics:
        """Advance the stream by ``dt`` seconds; optionally switch to a new goal orientation.

        Returns
        -------
        tuple of numpy.ndarray
            Orientation (4,), angular velocity (3,) and angular acceleration (3,).
        """
        run = self._stream
        if run is None:
            raise ValueError("call reset() before step()")
        if goal is not None:
            run.goal = rotations.normalize(_checks.finite_array(goal, "goal", (4,)), "goal")
            run.scale = self._scale(run.q0, run.goal)
        n_sub = substep_count(dt, run.max_substep)
        q, eta, forcing = self._advance(run, n_sub, dt / n_sub, record_every=n_sub)
        run.q, run.eta, run.t = q[-1], eta[-1], run.t + dt
        return self._outputs(run, run.q, run.eta, forcing[-1])

    def _config(self) -> dict[str, Any]:
        return self._discrete_config()

    def _learned(self) -> dict[str, np.ndarray]:
        return dict(q0=self._q0, goal=self._goal, scaled_dofs=self._scaled)

    def _restore(self, arrays: dict[str, np.ndarray]) -> None:
        # The saved quaternions are unit already: normalising them again (the setters) can move their
        # last bit (on an AVX2 + FMA host it did), and the loaded DMP would no longer be the saved one.
        for name in ("q0", "goal"):
            q = _checks.finite_array(arrays[name], name, (4,))
            if abs(float(np.linalg.norm(q)) - 1.0) > 1e-9:
                raise ValueError(f"the saved {name} is not a unit quaternion (norm {np.linalg.norm(q)!r})")
        self._q0, self._goal = (np.array(arrays[name], dtype=float) for name in ("q0", "goal"))
        self._scaled = arrays["scaled_dofs"].astype(bool)
