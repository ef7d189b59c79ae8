"""Simulation profiles: named sets of node parameter values, layered between the shipped
configuration and ``--set``.

ROS-free. A profile is ``bic_ros/config/profiles/<name>.yaml`` in the node-parameter layout::

    fri_sim:                    # node
      joint_stiffness: [...]    # parameter: value, checked against the node's schema
    vision:
      ...

``ideal`` is empty: every effect off, the simulator as it always was (the default).
``realistic`` switches on each imperfection of the real testbed with a value from a stated source
(docs/realistic_profile.md). The layers of a node's parameters, later ones winning: the schema's
defaults, ``bic_ros/config/<node>.yaml``, the profile, then ``--set`` (bringup, experiment
``set:``). bringup applies a profile with ``--profile NAME``, an experiment configuration with
``profile: NAME``; the name is the logic node's ``profile`` parameter, recorded in ``trial.json``,
and a resume under another profile is refused.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import yaml

from bic_ros.params.launch import CONFIG_DIR
from bic_ros.params import yaml_values
from bic_ros.params.schema import NodeSchema, ParameterError, Value, closest

PROFILES_DIR = CONFIG_DIR / "profiles"
DEFAULT_PROFILE = "ideal"
#: Parameters a profile may not set: they name the profile or are set per trial by the launcher.
NOT_IN_PROFILE = ("logic.profile", "logic.seed", "power.seed", "fri_sim.seed", "teacher.seed")


def profile_names(directory: Path = PROFILES_DIR) -> tuple[str, ...]:
    """The shipped profiles' names (file stems), sorted."""
    return tuple(sorted(p.stem for p in Path(directory).glob("*.yaml")))


def load_profile(name: str, schemas: Mapping[str, NodeSchema], directory: Path = PROFILES_DIR
                 ) -> dict[str, dict[str, Value]]:
    """``{node: {param: value}}`` of profile ``name``, every value checked and converted.

    Raises
    ------
    ParameterError
        One line: an unknown profile (with the closest name), a file that is not a mapping of
        node mappings, an unknown node or parameter, a value out of its range, or a parameter
        of :data:`NOT_IN_PROFILE`.
    """
    names = profile_names(directory)
    if name not in names:
        raise ParameterError(f"there is no profile {name!r}{closest(name, names)}; "
                             f"profiles: {', '.join(names)}")
    path = Path(directory) / f"{name}.yaml"
    try:
        raw = yaml_values.load(path.read_text()) or {}
    except yaml.YAMLError as err:
        raise ParameterError(f"profile {path} is not valid YAML: {' '.join(str(err).split())}") from None
    if not isinstance(raw, dict) or not all(isinstance(v, (dict, type(None))) for v in raw.values()):
        raise ParameterError(f"profile {path}: expected {{node: {{parameter: value}}}}")
    profile: dict[str, dict[str, Value]] = {}
    for node, section in raw.items():
        if node not in schemas:
            raise ParameterError(f"profile {path}: there is no node {node!r}{closest(str(node), schemas)}")
        for param, value in (section or {}).items():
            if f"{node}.{param}" in NOT_IN_PROFILE:
                raise ParameterError(f"profile {path}: {node}.{param} cannot be part of a profile")
            try:
                profile.setdefault(node, {})[str(param)] = schemas[node].check(str(param), value)
            except ParameterError as err:
                raise ParameterError(f"profile {path}: {err}") from None
    return profile


def with_profile(configured: Mapping[str, Mapping], name: str, schemas: Mapping[str, NodeSchema],
                 directory: Path = PROFILES_DIR) -> dict[str, dict[str, Value]]:
    """Per node, ``configured`` (the params files' values) with profile ``name`` laid over it."""
    return lay_over(configured, load_profile(name, schemas, directory), schemas)


def lay_over(configured: Mapping[str, Mapping], layer: Mapping[str, Mapping],
             schemas: Mapping[str, NodeSchema]) -> dict[str, dict[str, Value]]:
    """Per node of ``schemas``, ``configured``'s values with ``layer``'s winning."""
    return {node: {**configured.get(node, {}), **layer.get(node, {})} for node in schemas}
