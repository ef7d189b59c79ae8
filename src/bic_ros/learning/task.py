"""The ball-in-a-cup task: what an observed rollout is worth (thesis 6.1, 6.3), apart from how it ran.

As in dmpbbo, a *task* evaluates a rollout and knows nothing of how it was performed: the
:class:`~bic_ros.learning.executor.Observation` may come from the node graph, the in-process
simulator or a real robot. Rules:

- reward (eq 36): exp(−α d²) of the rim-crossing distance d from the configured source — the
  camera (``vision``) or the simulator's ``ground_truth``; 0 without a downward crossing. In the
  thesis' plane-constrained task (``miss_axes="y"``) d is the horizontal y miss; in free space
  (``"xy"``, issue 19) d² = dx² + dy², the miss vector the two fused Kinects (or the simulator)
  measure, so a throw in front of or behind the cup is no longer rewarded as a hit;
  ``None`` (the rollout is *discarded*, as the thesis discarded them) when vision was lost;
- a rollout the KRC stopped (safety stop) earns 0, whatever the ball did;
- success: the ball in the cup, judged by vision (a crossing seen and the ball then in the cup,
  not aborted) or by the ground truth.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NotRequired, TypedDict

import numpy as np

from bic_ros.learning.executor import Observation
from bic_ros.power.trial import CROSSING, NO_CROSSING, rollout_reward

SOURCES = ("vision", "ground_truth")
#: The components of the rim-crossing miss the reward reads: the thesis' y, or x and y (free space).
MISS_AXES = ("y", "xy")


class Evaluation(TypedDict):
    """The task's verdict on one rollout (fields of the journal's rollout record)."""

    outcome: str
    distance: float | None
    """The y miss at the crossing (signed), m."""
    reward: float | None
    discarded: bool
    success: bool
    ground_truth_in_cup: bool | None
    miss_x: NotRequired[float | None]
    """Free space only: the x miss at the crossing (signed), m."""


@dataclass(frozen=True)
class BallInCupTask:
    """Reward and success of a ball-in-a-cup rollout.

    Parameters
    ----------
    reward_source, success_judge : {"vision", "ground_truth"}
        Where the crossing distance, and the verdict "ball in the cup", come from.
    alpha : float
        α of eq 36, 1/m².
    miss_axes : {"y", "xy"}
        The miss components in d² (module docstring); ``"xy"`` adds the evaluation's ``miss_x``.
    """

    reward_source: str = "vision"
    success_judge: str = "vision"
    alpha: float = 100.0
    miss_axes: str = "y"

    def __post_init__(self) -> None:
        if self.reward_source not in SOURCES or self.success_judge not in SOURCES:
            raise ValueError(f"reward_source and success_judge must be one of {SOURCES}, got "
                             f"{self.reward_source!r}, {self.success_judge!r}")
        if not self.alpha > 0 or self.alpha == float("inf"):
            raise ValueError(f"alpha must be a finite value > 0, got {self.alpha!r}")
        if self.miss_axes not in MISS_AXES:
            raise ValueError(f"miss_axes must be one of {MISS_AXES}, got {self.miss_axes!r}")

    @property
    def needs_vision(self) -> bool:
        return "vision" in (self.reward_source, self.success_judge)

    @property
    def needs_ground_truth(self) -> bool:
        return "ground_truth" in (self.reward_source, self.success_judge)

    def evaluate(self, observed: Observation) -> Evaluation:
        """Reward (eq 36) and success of a performed rollout, from the configured sources."""
        truth, seen = observed.ground_truth, observed.vision
        if self.needs_vision and seen is None:
            raise ValueError("the task judges by vision but the rollout has no vision outcome")
        if self.needs_ground_truth and truth is None:
            raise ValueError("the task judges by the ground truth but the executor has none (a real robot)")
        if self.reward_source == "vision":
            outcome, distance = seen["outcome"], seen["distance_m"]
            miss_x = seen.get("miss_x_m")
            if self.miss_axes == "xy" and outcome == CROSSING and miss_x is None:
                raise ValueError("the task rewards the x miss too (miss_axes xy) but vision measured only y: "
                                 "free space needs the two fused Kinects (vision fused:=true)")
        else:
            distance, miss_x = truth["crossing_distance"], truth.get("crossing_x_distance")
            outcome = CROSSING if distance is not None else NO_CROSSING
        radial = distance if self.miss_axes == "y" or distance is None else float(np.hypot(miss_x, distance))
        reward = rollout_reward(outcome, radial, self.alpha)
        if observed.aborted and reward is not None:
            reward = 0.0  # a rollout the KRC stopped (safety stop) earns nothing, whatever the ball did
        if self.success_judge == "vision":
            success = seen["outcome"] == CROSSING and bool(seen["ball_in_cup"]) and not observed.aborted
        else:
            success = bool(truth["ball_in_cup"])
        verdict: Evaluation = {"outcome": outcome, "distance": distance, "reward": reward,
                               "discarded": reward is None, "success": bool(success),
                               "ground_truth_in_cup": None if truth is None else bool(truth["ball_in_cup"])}
        if self.miss_axes == "xy":  # the plane-constrained record keeps its fields (and its bytes)
            verdict["miss_x"] = miss_x if distance is not None else None
        return verdict
