"""Free space (issue 19, the thesis' future work): the values that lift the plane constraint.

ROS-free. The thesis constrains the cup to the y-z plane and rewards the y miss only (section 6.1);
its robot then learned throws in front of or behind the cup (ch. 7), and it names the remedy:
learn in free space, measured by two cameras (5.5, 5.6). ``bringup.py --free-space`` and an
experiment's ``free_space: true`` lay this layer over the profile (``--set`` still wins):

- ``fri_sim``: the second Kinect (``side_camera``) and a teaching mode compliant in x, y and z
  (:data:`~bic_ros.kuka_fri_sim.impedance.FREE_SPACE_TEACHING_STIFFNESS`), so the teacher (the
  simulated hand or a person at the interactive recorder) moves the cup in 3-D;
- ``vision``: the two views fused (``fused``), the miss vector (dx, dy) at the crossing;
- ``logic``: x, y and z DMPs perturbed (3 x 55 weights, each DoF's correlated noise with its own
  γ, eq 41) and the reward exp(−α(dx² + dy²)) (``miss_axes: xy``, eq 36 generalised);
- ``teacher``: the 3-D reference path the path search found for the profile
  (``reference_path_free_space[_PROFILE].yaml``, ``scripts/find_teacher_path.py --free-space``).
"""

from __future__ import annotations

from collections.abc import Mapping

from bic_ros.kuka_fri_sim.impedance import FREE_SPACE_TEACHING_STIFFNESS
from bic_ros.params.profiles import DEFAULT_PROFILE, lay_over
from bic_ros.params.schema import NodeSchema, Value

FREE_SPACE: dict[str, dict[str, Value]] = {
    "fri_sim": {"side_camera": True, "teaching_stiffness": FREE_SPACE_TEACHING_STIFFNESS},
    "vision": {"fused": True},
    "logic": {"perturbed_dofs": ("x", "y", "z"), "miss_axes": "xy"},
}


def teacher_path_file(profile: str, free_space: bool) -> str:
    """The shipped reference path of the teacher under ``profile`` (file name in config/teacher)."""
    suffix = "" if profile == DEFAULT_PROFILE else f"_{profile}"
    return f"reference_path{'_free_space' if free_space else ''}{suffix}.yaml"


def free_space_layer(profile: str, schemas: Mapping[str, NodeSchema]) -> dict[str, dict[str, Value]]:
    """``{node: {param: value}}`` of free space under ``profile``, checked against ``schemas``."""
    layer = {node: dict(values) for node, values in FREE_SPACE.items()}
    layer["teacher"] = {"path_file": teacher_path_file(profile, True)}
    return {node: {name: schemas[node].check(name, value) for name, value in values.items()}
            for node, values in layer.items()}


def with_free_space(configured: Mapping[str, Mapping], profile: str, schemas: Mapping[str, NodeSchema]
                    ) -> dict[str, dict[str, Value]]:
    """Per node, ``configured`` (params files and profile) with the free-space layer laid over it."""
    return lay_over(configured, free_space_layer(profile, schemas), schemas)
