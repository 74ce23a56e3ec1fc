"""``rled-control frames --urdf PATH | --robot NAME``: the frames a tip may be, leaves marked.

The URDF may also be given as a positional argument (``rled-control frames URDF``).
"""

from __future__ import annotations

import argparse

from rled_control.arm.model import describe_frames
from rled_control.commands.arm_options import add_arm_arguments, urdf_from_arguments


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Declare the command's arguments."""
    add_arm_arguments(parser, positional=True, tip=False)
    parser.add_argument(
        "--leaves", action="store_true", help="list only the leaf links (ends of the tree)"
    )


def run(args: argparse.Namespace) -> int:
    """Print one row per frame: name, link/joint, DOF from the base, leaf marker."""
    path = urdf_from_arguments(args)
    if path is None:  # argparse requires one of them
        raise ValueError("no URDF named")
    frames = describe_frames(path)
    if args.leaves:
        frames = tuple(frame for frame in frames if frame.leaf)
    width = max([len(frame.name) for frame in frames] + [5])
    print(f"{'frame':<{width}}  kind   DOF  leaf  moving joints from the base")
    for frame in frames:
        marker = "*" if frame.leaf else ""
        joints = " → ".join(frame.chain) if frame.chain else "(none: fixed to the base)"
        print(f"{frame.name:<{width}}  {frame.kind:<5}  {frame.dof:>3}  {marker:^4}  {joints}")
    print(f"\n{len(frames)} frames; * marks leaf links (no joint's parent), the usual tips.")
    return 0
