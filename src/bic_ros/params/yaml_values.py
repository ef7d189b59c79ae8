"""YAML read as ROS 2 reads parameter values.

PyYAML implements YAML 1.1, whose floats need a dot: ``1e-05`` (what ``repr`` and ``json.dumps``
write for 0.00001) and ``1E4`` are strings there, while rcl's parameter parser and YAML 1.2 read
them as doubles. Every params file, profile, experiment configuration and ``--set`` value is read
with :func:`load`, which adds YAML 1.2's exponent-only floats to PyYAML's safe schema.
"""

from __future__ import annotations

import re
from typing import Any

import yaml


class _Loader(yaml.SafeLoader):
    """The safe loader with YAML 1.2's floats that have an exponent and no dot."""


# add_implicit_resolver copies the parent's table before adding to it: SafeLoader is unchanged.
_Loader.add_implicit_resolver("tag:yaml.org,2002:float",
                              re.compile(r"^[-+]?[0-9][0-9_]*[eE][-+]?[0-9]+$"), list("-+0123456789"))


def load(text: str) -> Any:
    """The document in ``text`` (YAML 1.1 safe schema, plus ``1e-5`` as a float)."""
    return yaml.load(text, Loader=_Loader)  # noqa: S506 - a subclass of SafeLoader


def one_line(err: Exception) -> str:
    """An error's text on one line (PyYAML's messages span several: the problem, then where)."""
    return " ".join(str(err).split())
