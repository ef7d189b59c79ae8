"""Command lines of bic_ros' scripts: a usage error is one line and exit code 2, numbers are checked.

ROS-free. The project's rule for bad input is one clear line and a non-zero exit before anything
moves (``bic_ros.exit_codes.BAD_INPUT``); :class:`argparse.ArgumentParser` prints its usage
paragraph before the error, so :class:`ArgumentParser` prints only the error line, naming
``--help``. The ``type=`` converters refuse a count or a duration out of range at parse time, before
a script simulates or starts a node, with the argument named by argparse.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import NoReturn

from bic_ros import exit_codes


class ArgumentParser(argparse.ArgumentParser):
    """An :class:`argparse.ArgumentParser` whose usage errors are one line naming ``--help``."""

    def error(self, message: str) -> NoReturn:
        self.exit(exit_codes.BAD_INPUT, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _number(text: str, kind: type, low: float, low_open: bool) -> int | float:
    try:
        value = kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{'an integer' if kind is int else 'a number'} is expected, "
                                         f"got {text!r}") from None
    if kind is float and not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"a finite number is expected, got {text!r}")
    if value < low or (low_open and value == low):
        raise argparse.ArgumentTypeError(f"must be {'>' if low_open else '>='} {low:g}, got {text}")
    return value


def positive_int(text: str) -> int:
    """``type=`` for a count that must be at least 1."""
    return _number(text, int, 1, False)


def non_negative_int(text: str) -> int:
    """``type=`` for a count or seed that may be 0."""
    return _number(text, int, 0, False)


def positive_float(text: str) -> float:
    """``type=`` for a finite duration or size above 0."""
    return _number(text, float, 0.0, True)


def non_negative_float(text: str) -> float:
    """``type=`` for a finite amount that may be 0."""
    return _number(text, float, 0.0, False)


def domain_id(text: str) -> int:
    """``type=`` for a ``ROS_DOMAIN_ID`` (0-232, the range DDS maps to UDP ports)."""
    value = _number(text, int, 0, False)
    if value > 232:
        raise argparse.ArgumentTypeError(f"a ROS domain id is 0-232, got {text}")
    return value


def existing_path(text: str) -> Path:
    """``type=`` for an input file or directory that must exist."""
    path = Path(text).expanduser()
    if not path.exists():
        raise argparse.ArgumentTypeError(f"{text} does not exist")
    return path
