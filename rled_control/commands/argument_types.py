"""Argument types of the command line: numbers checked where argparse reads them.

Each function is an ``argparse`` ``type=``: it turns the text into a value or raises
``argparse.ArgumentTypeError`` with what was wrong and what is valid, which argparse prints
as a usage error (exit status 2) naming the option.
"""

from __future__ import annotations

import argparse
import math


def finite_number(text: str) -> float:
    """A finite number (``nan`` and ``inf`` are refused)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def positive_number(text: str) -> float:
    """A finite number > 0."""
    value = finite_number(text)
    if not value > 0.0:
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return value


def horizon_seconds(text: str) -> float:
    """A simulated duration [s]: finite, at least :data:`~.simulation.settings.MIN_HORIZON`."""
    from rled_control.integration.settings import MIN_HORIZON

    value = finite_number(text)
    if not value >= MIN_HORIZON:
        raise argparse.ArgumentTypeError(f"must be at least {MIN_HORIZON:g} seconds, got {text}")
    return value


def seed(text: str) -> int:
    """A random seed: an integer >= 0."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"a seed is an integer >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"a seed is an integer >= 0, got {text}")
    return value


def relative_error(text: str) -> float:
    """A relative error in [0, 1) (0.2 for ±20 %)."""
    value = finite_number(text)
    if not 0.0 <= value < 1.0:
        raise argparse.ArgumentTypeError(
            f"a relative error lies in [0, 1) (e.g. 0.2 for ±20 %), got {text}"
        )
    return value


def port(text: str) -> int:
    """A TCP port: an integer in 1..65535."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"a port is an integer, got {text!r}") from None
    if not 1 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"a port lies in 1..65535, got {text}")
    return value


def assignment(text: str) -> tuple[str, object]:
    """``PATH=VALUE`` of ``--set``: a scenario path and a YAML value (``controller.gains.k_p=1``).

    Raises:
        argparse.ArgumentTypeError: no ``=``, an empty path, or a value that is not YAML.
    """
    import yaml

    from rled_control.support.safe_yaml import load_yaml

    path, separator, value = text.partition("=")
    if not separator or not path.strip():
        raise argparse.ArgumentTypeError(
            f"expected PATH=VALUE (e.g. controller.gains.k_p=150), got {text!r}"
        )
    try:
        return path.strip(), load_yaml(value)
    except yaml.YAMLError as error:
        raise argparse.ArgumentTypeError(f"the value of {text!r} is not YAML: {error}") from None


def add_plugin_argument(parser: argparse.ArgumentParser) -> None:
    """Declare ``--plugin PATH_OR_MODULE`` (repeatable; :func:`rled_control.cli.main` imports it).

    The CLI imports the plug-ins before it builds its parser, so that their controllers are
    choices of ``--controller`` and ``--controllers``; the option is declared here for the
    help text and so that the parser accepts it.
    """
    parser.add_argument(
        "--plugin",
        action="append",
        default=[],
        metavar="PATH_OR_MODULE",
        dest="plugins",
        help="import a plug-in first (a .py file or a module) that registers controllers; "
        "repeatable",
    )
