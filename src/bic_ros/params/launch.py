"""What a launcher checks before it starts a process: params files and ``--set NODE.PARAM=VALUE``.

ROS-free. Everything is checked against the node schemas (:data:`bic_ros.params.nodes.SCHEMAS`)
and converted to the declared types, so the node receives what it declared (an int given for a
double arrives as a double); every refusal is one :class:`ParameterError` line.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

import yaml

from bic_ros.params import yaml_values
from bic_ros.params.schema import NodeSchema, ParameterError, Value, closest

#: The shipped node configuration (package data, so an installed package finds it).
CONFIG_DIR = Path(str(files("bic_ros") / "config"))
#: Keys of a params file that address a node (rcl also takes the ``/**`` wildcard).
_WILDCARD = "/**"


def schema_for(node: str, schemas: dict[str, NodeSchema]) -> NodeSchema:
    """The schema of ``node``; :class:`ParameterError` with the closest node name otherwise."""
    if node not in schemas:
        raise ParameterError(f"there is no node {node!r}{closest(node, schemas)}; "
                             f"nodes: {', '.join(schemas)}")
    return schemas[node]


def parse_set(items: list[str], schemas: dict[str, NodeSchema]) -> dict[str, dict[str, Value]]:
    """``["logic.n_kernels=40", ...]`` → ``{"logic": {"n_kernels": 40}}``, checked and converted.

    Values are YAML (``40``, ``.5``, ``[1, 2]``, ``"text"``), as ``ros2 run --ros-args -p`` reads them.
    """
    overrides: dict[str, dict[str, Value]] = {}
    for item in items:
        key, sep, text = item.partition("=")
        node, dot, name = key.partition(".")
        if not sep or not dot or not node or not name:
            raise ParameterError(f"--set wants NODE.PARAM=VALUE, got {item!r}")
        try:
            value = yaml_values.load(text)
        except yaml.YAMLError as err:
            raise ParameterError(f"--set {item}: the value is not YAML "
                                 f"({yaml_values.one_line(err)})") from None
        overrides.setdefault(node, {})[name] = check_override(node, name, value, schemas)
    return overrides


def check_override(node: str, name: str, value: object, schemas: dict[str, NodeSchema]) -> Value:
    """One ``NODE.PARAM`` value (an experiment's ``set:`` entry, a ``--set``) checked and converted."""
    return schema_for(node, schemas).check(name, value)


def load_params_file(path: Path, schema: NodeSchema) -> dict[str, Value]:
    """The parameters a ROS params file gives ``schema.node``, checked and converted.

    The file is ``{<node> | /<node> | /**: {ros__parameters: {name: value}}}``; a YAML error, any
    other structure or a section for another node is refused with one line naming the file.
    """
    try:
        raw = yaml_values.load(Path(path).read_text())
    except OSError as err:
        raise ParameterError(f"params file {path}: {yaml_values.one_line(err)}") from None
    except yaml.YAMLError as err:
        raise ParameterError(f"params file {path} is not valid YAML: {yaml_values.one_line(err)}") from None
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise ParameterError(f"params file {path}: expected {{{schema.node}: {{ros__parameters: {{...}}}}}}, "
                             f"got a {type(raw).__name__}")
    values: dict[str, Value] = {}
    for key, section in raw.items():
        if str(key).lstrip("/") != schema.node and key != _WILDCARD:
            raise ParameterError(f"params file {path}: section {key!r} is not for node {schema.node}"
                                 f"{closest(str(key), [schema.node])}")
        if not isinstance(section, dict) or set(section) != {"ros__parameters"} or \
                not isinstance(section["ros__parameters"], (dict, type(None))):
            raise ParameterError(f"params file {path}: section {key!r} must hold exactly ros__parameters: "
                                 "{name: value, ...}")
        for name, value in (section["ros__parameters"] or {}).items():
            try:
                values[str(name)] = schema.check(str(name), value)
            except ParameterError as err:
                raise ParameterError(f"params file {path}: {err}") from None
    return values


def load_config_dir(config_dir: Path, schemas: dict[str, NodeSchema]) -> dict[str, dict[str, Value]]:
    """Per node, the checked values of ``<config_dir>/<node>.yaml`` (empty when there is none)."""
    if not Path(config_dir).is_dir():
        raise ParameterError(f"configuration directory {config_dir} does not exist")
    paths = {node: Path(config_dir) / f"{node}.yaml" for node in schemas}
    return {node: load_params_file(path, schemas[node]) if path.exists() else {}
            for node, path in paths.items()}
