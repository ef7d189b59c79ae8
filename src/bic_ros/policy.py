"""The ball-in-a-cup policy of the thesis (section 6.1): DMPs learned from one demonstration.

In the thesis' plane-constrained task the commanded x stays constant; y and z each have a discrete
DMP whose weights are the policy parameters θ that PoWER perturbs (55 kernels each, 110
parameters). In free space (issue 19, the thesis' future work, ch. 7) x has a DMP of its own too,
learned from the demonstration's x and perturbed with y and z (165 parameters). The orientation
is replayed unperturbed, by default as the thesis' four quaternion-component DMPs (renormalised),
or held constant. All DMPs share one canonical system (Figure 16): the x and orientation DMPs
reuse the timing the y-z DMP found, so the plane-constrained policy is the same whether or not an
x DMP exists.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bic_ros.demo_bag import Demo
from bic_ros.dmp.discrete import DiscreteDMP
from bic_ros.dmp.quaternion import orientation_from_components
from bic_ros.dmp.rotations import make_continuous, normalize

POSITION_DOFS = ("x", "y", "z")
#: The thesis' policy: y and z perturbed, x constant (section 6.1).
PLANE_DOFS = ("y", "z")
ORIENTATIONS = ("components", "constant")


@dataclass(frozen=True)
class CommandedTrajectory:
    """Poses for every FRI cycle: ``t`` (n,), ``positions`` (n, 3), ``quaternions`` (n, 4) x,y,z,w."""

    t: np.ndarray
    positions: np.ndarray
    quaternions: np.ndarray


class BallInCupPolicy:
    """DMP policy learned from ``demo``.

    Parameters
    ----------
    demo : Demo
        The demonstrated TCP trajectory (e.g. from :func:`bic_ros.demo_bag.load_demo`).
    n_kernels, alpha_z, alpha_x, width_scale :
        DMP meta-parameters (:class:`bic_ros.dmp.DiscreteDMP`).
    perturbed : sequence of {"x", "y", "z"}
        DoFs whose weights form θ, in this order (thesis: y and z; free space: x, y and z). x is
        commanded constant unless it is perturbed.
    orientation : {"components", "constant"}
        How the orientation is commanded.

    Raises
    ------
    ValueError
        Unknown DoF/orientation mode, or a demonstration too short for ``n_kernels`` (fewer than
        two samples per kernel inside the detected movement).
    """

    def __init__(self, demo: Demo, n_kernels: int = 55, alpha_z: float = 25.0, alpha_x: float | None = None,
                 width_scale: float | None = None, perturbed=PLANE_DOFS, orientation: str = "components"):
        perturbed = tuple(perturbed)
        unknown = any(d not in POSITION_DOFS for d in perturbed)
        if not perturbed or unknown or len(set(perturbed)) != len(perturbed):
            raise ValueError(f"perturbed DoFs must be a non-empty subset of {POSITION_DOFS}, got {perturbed}")
        if orientation not in ORIENTATIONS:
            raise ValueError(f"orientation must be one of {ORIENTATIONS}, got {orientation!r}")
        options = dict(n_kernels=n_kernels, alpha_z=alpha_z, alpha_x=alpha_x)
        if width_scale is not None:
            options["width_scale"] = width_scale
        self.position_dmp = DiscreteDMP(2, **options).fit(demo.t, demo.position[:, 1:3])
        timing = self.position_dmp.timing
        inside = np.count_nonzero((demo.t >= timing.start) & (demo.t <= timing.start + timing.tau))
        if inside < 2 * n_kernels:
            raise ValueError(f"the demonstration has {inside} samples in its movement ({timing.tau:.2f} s at "
                             f"{demo.rate_hz:.0f} Hz); {n_kernels} kernels need at least {2 * n_kernels}")
        start = int(np.searchsorted(demo.t, timing.start))
        self.x = float(demo.position[min(start, len(demo.t) - 1), 0])
        quats = make_continuous(normalize(demo.orientation, "orientation"))
        self.orientation = orientation
        self.start_quaternion = quats[min(start, len(demo.t) - 1)]
        self.orientation_dmp = DiscreteDMP(4, **options).fit(demo.t, quats, timing=timing) \
            if orientation == "components" else None
        # x only gets a DMP when it is learned: the y-z DMP (and so the thesis' policy) is fitted alone
        self.x_dmp = DiscreteDMP(1, **options).fit(demo.t, demo.position[:, :1], timing=timing) \
            if "x" in perturbed else None
        self.perturbed = perturbed

    def _dof_weights(self, dof: str) -> np.ndarray:
        """The learned weights of one DoF, (n_kernels,) (a copy)."""
        if dof == "x":
            return self.x_dmp.weights[0]
        return self.position_dmp.weights[PLANE_DOFS.index(dof)]

    @property
    def tau(self) -> float:
        return self.position_dmp.tau

    @property
    def n_kernels(self) -> int:
        return self.position_dmp.n_kernels

    @property
    def weights(self) -> np.ndarray:
        """Learned weights of the perturbed DoFs, (len(perturbed), n_kernels)."""
        return np.stack([self._dof_weights(d) for d in self.perturbed])

    @property
    def theta0(self) -> np.ndarray:
        """The initial policy parameters: the learned weights of the perturbed DoFs, dof-major."""
        return self.weights.ravel()

    def trajectory(self, theta: np.ndarray | None, cycle_time: float) -> CommandedTrajectory:
        """The commanded poses at the FRI rate for parameters ``theta`` (None: the learned policy)."""
        weights = {"x": None if self.x_dmp is None else self.x_dmp.weights, "yz": self.position_dmp.weights}
        if theta is not None:
            theta = np.asarray(theta, dtype=float)
            if theta.shape != self.theta0.shape or not np.all(np.isfinite(theta)):
                raise ValueError(f"theta must be {self.theta0.size} finite values, got shape {theta.shape}")
            for dof, row in zip(self.perturbed, theta.reshape(len(self.perturbed), -1), strict=True):
                if dof == "x":
                    weights["x"] = row[None, :]
                else:
                    weights["yz"][PLANE_DOFS.index(dof)] = row
        yz = self.position_dmp.rollout(cycle_time, weights=weights["yz"])
        n = len(yz.t)
        x = np.full(n, self.x) if self.x_dmp is None else \
            self.x_dmp.rollout(cycle_time, weights=weights["x"], duration=yz.t[-1]).y[:, 0]
        positions = np.column_stack([x, yz.y])
        if self.orientation_dmp is None:
            quaternions = np.tile(self.start_quaternion, (n, 1))
        else:
            components = self.orientation_dmp.rollout(cycle_time, duration=yz.t[-1])
            quaternions = orientation_from_components(components).q
        return CommandedTrajectory(yz.t, positions, quaternions)
