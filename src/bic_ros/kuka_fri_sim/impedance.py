"""Cartesian impedance control of the LWR4+ (thesis section 5.3), as the KRC runs it at 1 kHz.

Control law (thesis section 5.3, after Schreiber et al. [85] and Albu-Schaeffer et al. [10]):

.. math::

    \\tau = J^T\\big(K_c\\,e(x_{cmd}, x_{msr}) - D\\,\\dot x + F_{cmd}\\big)
            + \\tau_{null} + c(q, \\dot q)

* ``e``: position error and the rotation vector of :math:`R_{cmd} R_{msr}^T` (world frame).
* ``K_c = diag(k)``: per-axis stiffness, <= 5000 N/m and <= 300 Nm/rad.
* ``D``: damping from the normalised damping ratios :math:`\\zeta` by the factorisation design
  :math:`D = A Z K_1 + K_1 Z A`, with :math:`A = \\Lambda^{1/2}`, :math:`K_1 = K_c^{1/2}`,
  :math:`Z = diag(\\zeta)` and the Cartesian inertia :math:`\\Lambda = (J M^{-1} J^T)^{-1}`;
  per axis it reduces to :math:`2\\zeta\\sqrt{k\\Lambda}`.
* ``c``: gravity, Coriolis and centrifugal torques of the arm with its tool (the ball and string
  are an external load, as for the real KRC).
* Null space: :math:`\\tau_{null} = (I - J^T \\Lambda J M^{-1})\\,M\\,(k_n(q_n - q) - d_n\\dot q)
  = (M - J^T \\Lambda J)(k_n(q_n - q) - d_n\\dot q)`, the dynamically consistent projection of
  an elbow-holding joint spring (unprojected and unscaled, it drove A1 past its speed limit).

Damping acts on :math:`-\\dot x`, not on a velocity error: with pose-only commands (what FRI's
Cartesian impedance offers) a moving setpoint is followed with a lag, which is why replayed
motions miss (thesis Figure 33). Optional feed-forward, off by default:

* ``"velocity"``: damping on :math:`\\dot x_{cmd} - \\dot x`;
* ``"full"``: additionally :math:`J^T \\Lambda(\\ddot x_{cmd} - \\dot J\\dot q)`.

Cost: the configuration-dependent matrices (:math:`\\Lambda`, ``D`` mapped to joint space, the
null-space projector) are refreshed by :meth:`CartesianImpedanceController.update_dynamics`,
which the caller runs every few steps; between refreshes only ``J`` and the pose error are
recomputed. ``torque`` needs the position and velocity stages (``mj_step1``) to be current.
"""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from .model import START_JOINT_POSITIONS, ModelIndex

MAX_TRANSLATIONAL_STIFFNESS = 5000.0  # N/m
MAX_ROTATIONAL_STIFFNESS = 300.0  # Nm/rad
FEEDFORWARD_MODES = ("none", "velocity", "full")
#: Stiffness presets of section 5.5: teaching leaves y and z free (the plane of motion).
TEACHING_STIFFNESS = (5000.0, 0.0, 0.0, 300.0, 300.0, 300.0)
#: Free space (issue 19): teaching leaves x, y and z free; the orientation stays held as in 5.5.
FREE_SPACE_TEACHING_STIFFNESS = (0.0, 0.0, 0.0, 300.0, 300.0, 300.0)
EXECUTION_STIFFNESS = (5000.0, 5000.0, 5000.0, 300.0, 300.0, 300.0)


def check_stiffness(stiffness: ArrayLike) -> np.ndarray:
    """Validate a 6-vector (x, y, z in N/m; rx, ry, rz in Nm/rad) against the KRC ranges."""
    k = np.asarray(stiffness, dtype=float)
    if k.shape != (6,) or not np.all(np.isfinite(k)):
        raise ValueError(f"stiffness must be 6 finite values, got {stiffness!r}")
    if np.any(k < 0) or np.any(k[:3] > MAX_TRANSLATIONAL_STIFFNESS) or np.any(
            k[3:] > MAX_ROTATIONAL_STIFFNESS):
        raise ValueError(f"stiffness out of range (0..{MAX_TRANSLATIONAL_STIFFNESS} N/m, "
                         f"0..{MAX_ROTATIONAL_STIFFNESS} Nm/rad): {k.tolist()}")
    return k


def check_damping(damping: ArrayLike) -> np.ndarray:
    """Validate 6 normalised damping ratios, each within 0..1."""
    z = np.asarray(damping, dtype=float)
    if z.shape != (6,) or not np.all(np.isfinite(z)) or np.any(z < 0) or np.any(z > 1):
        raise ValueError(f"damping must be 6 normalised ratios within 0..1, got {damping!r}")
    return z


class CartesianImpedanceController:
    """Joint torques of the KRC's Cartesian impedance law for one MuJoCo model.

    Parameters
    ----------
    model : mujoco.MjModel
        Model from :func:`bic_ros.kuka_fri_sim.model.load_model`.
    stiffness, damping : array (6,)
        Initial per-axis stiffness and normalised damping.
    null_stiffness, null_damping : float
        ``k_n`` (1/s^2) and ``d_n`` (1/s) of the elbow hold, scaled by M.
    null_posture : array (7,)
        Joint posture the null-space spring pulls towards.
    feedforward : {"none", "velocity", "full"}
        Feed-forward terms used (see module docstring).
    """

    def __init__(self, model: mujoco.MjModel, *, stiffness: ArrayLike = EXECUTION_STIFFNESS,
                 damping: ArrayLike = (0.7,) * 6, null_stiffness: float = 25.0, null_damping: float = 10.0,
                 null_posture: ArrayLike = START_JOINT_POSITIONS, feedforward: str = "none") -> None:
        if feedforward not in FEEDFORWARD_MODES:
            raise ValueError(f"feedforward must be one of {FEEDFORWARD_MODES}, got {feedforward!r}")
        if null_stiffness < 0 or null_damping < 0:
            raise ValueError("null_stiffness and null_damping must be >= 0")
        self.model = model
        self.index = ModelIndex.from_model(model)
        self.feedforward = feedforward
        self.null_stiffness = float(null_stiffness)
        self.null_damping = float(null_damping)
        self.null_posture = np.asarray(null_posture, dtype=float).copy()
        self.stiffness = check_stiffness(stiffness)
        self.damping = check_damping(damping)
        nv = model.nv
        self._jac = np.zeros((6, nv))
        # views made once: the 1 kHz loop's Python overhead is its cost, not its arithmetic
        self._jac_rows = (self._jac[:3], self._jac[3:])
        self._arm_jac = self._jac[:, self.index.arm_dof]
        self._minv_jt = np.zeros((6, nv))
        self._full_m = np.zeros((nv, nv))
        self._rot_local = np.zeros(3)
        self._error = np.zeros(6)
        self._error_parts = (self._error[:3], self._error[3:])
        self._regularisation = 1e-9 * np.eye(6)
        self._previous_jac: np.ndarray | None = None
        self._bound_data: mujoco.MjData | None = None
        self.cartesian_inertia = np.eye(6)
        self.cartesian_damping = np.zeros((6, 6))
        self._joint_damping = np.zeros((7, 7))
        self._null_spring = np.zeros((7, 7))

    @property
    def jacobian(self) -> np.ndarray:
        """TCP Jacobian (6 x 7: linear rows, then angular) from the last call."""
        return self._arm_jac

    def set_gains(self, stiffness: ArrayLike | None = None, damping: ArrayLike | None = None) -> None:
        """Change stiffness and/or damping; takes effect at the next ``update_dynamics``."""
        if stiffness is not None:
            self.stiffness = check_stiffness(stiffness)
        if damping is not None:
            self.damping = check_damping(damping)

    def update_jacobian(self, data: mujoco.MjData) -> np.ndarray:
        mujoco.mj_jacBody(self.model, data, *self._jac_rows, self.index.tcp_body)
        return self._arm_jac

    def update_dynamics(self, data: mujoco.MjData) -> None:
        """Refresh Lambda, the damping matrices and the null-space projector for the current q."""
        arm = self.index.arm_dof
        self.update_jacobian(data)
        mujoco.mj_solveM(self.model, data, self._minv_jt, self._jac)  # rows: J M^-1
        jmj = self._minv_jt @ self._jac.T
        lam = np.linalg.inv(jmj + self._regularisation)
        lam = 0.5 * (lam + lam.T)
        w, v = np.linalg.eigh(lam)
        sqrt_lam = (v * np.sqrt(np.clip(w, 0.0, None))) @ v.T
        k_sqrt_z = np.sqrt(self.stiffness) * self.damping
        damping = sqrt_lam * k_sqrt_z[None, :] + k_sqrt_z[:, None] * sqrt_lam  # A Z K1 + K1 Z A
        mujoco.mj_fullM(self.model, data, self._full_m)
        jac = self.jacobian
        projector = self._full_m[arm, arm] - jac.T @ lam @ jac  # (I - J^T Lambda J M^-1) M
        self.cartesian_inertia = lam
        self.cartesian_damping = damping
        self._joint_damping = jac.T @ damping @ jac + self.null_damping * projector
        self._null_spring = self.null_stiffness * projector

    def torque(self, data: mujoco.MjData, position: ArrayLike, quaternion_wxyz: ArrayLike, wrench: ArrayLike,
               velocity: ArrayLike | None = None, acceleration: ArrayLike | None = None) -> np.ndarray:
        """Commanded joint torques (7,) before saturation.

        Parameters
        ----------
        data : mujoco.MjData
            State with position and velocity stages computed (``mj_step1`` or ``mj_forward``).
        position : array (3,)
            Commanded TCP position, m.
        quaternion_wxyz : array (4,)
            Commanded TCP orientation, unit quaternion in MuJoCo order (w, x, y, z).
        wrench : array (6,)
            Superposed force/torque ``F_cmd`` at the TCP in world axes (N, Nm).
        velocity, acceleration : array (6,) or None
            Commanded TCP twist and its derivative (world axes), used by the feed-forward modes.
        """
        pos, quat, rot, q, qd, bias = self._state_views(data)
        jac = self.update_jacobian(data)
        linear_error, angular_error = self._error_parts
        np.subtract(position, pos, out=linear_error)
        mujoco.mju_subQuat(self._rot_local, quaternion_wxyz, quat)
        np.matmul(rot, self._rot_local, out=angular_error)
        cartesian = self.stiffness * self._error
        cartesian += wrench
        if self.feedforward != "none":
            cartesian = cartesian + self.cartesian_damping @ velocity
            if self.feedforward == "full":
                jdot_qd = ((jac - self._previous_jac) @ qd / self.model.opt.timestep
                           if self._previous_jac is not None else 0.0)
                cartesian = cartesian + self.cartesian_inertia @ (acceleration - jdot_qd)
                self._previous_jac = jac.copy()
        # the sum in place, term by term in the order of the law (the same floating-point result)
        tau = jac.T @ cartesian
        tau -= self._joint_damping @ qd
        tau += self._null_spring @ (self.null_posture - q)
        tau += bias
        return tau

    def _state_views(self, data: mujoco.MjData) -> tuple:
        """Views into ``data`` used every step, created once per MjData (saves Python overhead)."""
        if data is not self._bound_data:
            idx = self.index
            self._bound_data = data
            self._views = (data.xpos[idx.tcp_body], data.xquat[idx.tcp_body],
                           data.xmat[idx.tcp_body].reshape(3, 3), data.qpos[idx.arm_qpos],
                           data.qvel[idx.arm_dof], data.qfrc_bias[idx.arm_dof])
        return self._views


def joint_hold_torque(model: mujoco.MjModel, data: mujoco.MjData, index: ModelIndex, q_ref: ArrayLike,
                      qd_ref: ArrayLike | None = None, *, bandwidth: float = 20.0) -> np.ndarray:
    """Critically damped joint-space PD about ``q_ref``, scaled by the inertia, plus c(q, qd).

    :math:`\\tau = M(\\omega^2 (q_{ref} - q) + 2\\omega(\\dot q_{ref} - \\dot q)) + c`, the same
    closed-loop bandwidth ``omega`` (rad/s) on every joint. The KRC's joint motion (PTP to the
    start pose) and its brake hold after a safety stop.
    """
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    arm = index.arm_dof
    q = data.qpos[index.arm_qpos]
    qd = data.qvel[arm]
    qd_err = -qd if qd_ref is None else np.asarray(qd_ref) - qd
    acceleration = bandwidth ** 2 * (np.asarray(q_ref) - q) + 2.0 * bandwidth * qd_err
    return full[arm, arm] @ acceleration + data.qfrc_bias[arm]
