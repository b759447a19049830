"""Input checks shared by every package: the error a user mistake raises and the checks of numbers.

The command line and the nodes print ``str(err)`` of an InputError as their one-line message and
exit with code 2.
"""
from __future__ import annotations

import math


class InputError(ValueError):
    """A user-supplied value that is out of range or malformed."""


def check_finite(name: str, value: float) -> float:
    """Return ``value`` as float, or raise InputError if it is not a finite number."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(x):
        raise InputError(f"{name} must be finite, got {value!r}")
    return x


def check_ustar(ustar: float) -> float:
    """Validate a reduced velocity U* > 0."""
    u = check_finite("U*", ustar)
    if u <= 0.0:
        raise InputError(f"U* must be > 0, got {u:g}")
    return u


def read_yaml_mapping(path, what: str) -> dict:
    """The mapping a YAML file holds (read with the safe loader); InputError, one line naming the
    file as `what PATH`, when it is missing, not YAML or not a mapping."""
    from pathlib import Path

    import yaml

    try:
        data = yaml.safe_load(Path(path).read_text())
    except FileNotFoundError:
        raise InputError(f"{what} not found: {path}") from None
    except yaml.YAMLError as err:
        raise InputError(f"{what} {path} is not valid YAML: {str(err).splitlines()[0]}") from None
    if not isinstance(data, dict):
        raise InputError(f"{what} {path} must hold a mapping")
    return data
