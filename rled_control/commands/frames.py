"""``rled-control frames URDF``: the frames a tip may be, the chain's leaf links marked."""

from __future__ import annotations

import argparse

from rled_control.model import describe_frames, example_robot_data_urdf


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Declare the command's arguments."""
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("urdf", nargs="?", help="URDF file")
    source.add_argument("--robot", help="example-robot-data robot name instead of a URDF file")
    parser.add_argument(
        "--leaves", action="store_true", help="list only the leaf links (ends of the tree)"
    )


def run(args: argparse.Namespace) -> int:
    """Print one row per frame: name, link/joint, DOF from the base, leaf marker."""
    path = example_robot_data_urdf(args.robot)[0] if args.robot else args.urdf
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
