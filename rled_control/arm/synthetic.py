"""Synthetic serial arms as URDF text, for tests, benchmarks and experiments.

:func:`serial_arm_urdf` writes a fixed-base chain of ``n`` moving joints with physically
consistent links (uniform cylinders with their mass, centre of mass and inertia), simple
visual geometry, joint limits, optional prismatic joints and optional ``rpy`` offsets between
the links, and a tip frame ``tip`` on the last link. The same seed gives the same arm.
:func:`planar_arm_urdf` writes a planar arm (joints about z) with ``<collision>`` geometry,
whose links collide where it folds onto itself.
"""

from __future__ import annotations

from collections.abc import Collection

import numpy as np

#: Density of the links' material [kg/m³] (aluminium).
DENSITY = 2700.0
#: Radius of every link's cylinder [m].
LINK_RADIUS = 0.03


def _inertial(length: float, radius: float) -> str:
    """``<inertial>`` of a uniform cylinder of the given length along the link's z axis."""
    mass = DENSITY * np.pi * radius**2 * length
    across = mass * (3 * radius**2 + length**2) / 12.0
    along = mass * radius**2 / 2.0
    return (
        f'<inertial><origin xyz="0 0 {length / 2:.6f}" rpy="0 0 0"/><mass value="{mass:.6f}"/>'
        f'<inertia ixx="{across:.6e}" ixy="0" ixz="0" iyy="{across:.6e}" iyz="0" '
        f'izz="{along:.6e}"/></inertial>'
    )


def _visual(length: float, radius: float) -> str:
    return (
        f'<visual><origin xyz="0 0 {length / 2:.6f}" rpy="0 0 0"/><geometry>'
        f'<cylinder radius="{radius:.4f}" length="{length:.6f}"/></geometry>'
        '<material name="link"><color rgba="0.3 0.5 0.8 1"/></material></visual>'
    )


def serial_arm_urdf(
    n: int,
    *,
    seed: int = 0,
    prismatic: Collection[int] = (),
    rpy_offsets: bool = False,
    total_length: float = 1.0,
) -> str:
    """URDF text of a fixed-base serial arm with ``n`` moving joints and a tip frame ``tip``.

    Link k has length ``total_length / n`` scaled by a seeded factor in [0.7, 1.3] and is a
    uniform aluminium cylinder along its z axis. Joint 0 turns about z (the vertical), the
    following revolute joints about y or x alternately (so the arm can lift against gravity);
    joints whose index is in ``prismatic`` slide along their link instead (limits 0 to 0.3 of
    the link length). With ``rpy_offsets``, each joint origin carries a seeded rotation of up
    to 0.3 rad about each axis.

    Args:
        n: number of moving joints (≥ 1).
        seed: seed of the link lengths and offsets.
        prismatic: indices of the joints that are prismatic.
        rpy_offsets: give the joint origins seeded roll-pitch-yaw offsets.
        total_length: nominal length of the whole chain [m].

    Raises:
        ValueError: ``n`` < 1 or a prismatic index outside 0..n-1.
    """
    if n < 1:
        raise ValueError(f"n must be at least 1, got {n}")
    bad = [k for k in prismatic if not 0 <= k < n]
    if bad:
        raise ValueError(f"prismatic joint indices {bad} are outside 0..{n - 1}")
    rng = np.random.default_rng(seed)
    lengths = total_length / n * rng.uniform(0.7, 1.3, size=n)
    parts = [
        f'<robot name="serial_{n}dof_seed{seed}">',
        '<link name="base_link"><visual><geometry><box size="0.1 0.1 0.02"/></geometry>'
        "</visual></link>",
    ]
    parent, offset = "base_link", 0.02
    for k in range(n):
        link = f"link{k + 1}"
        rpy = rng.uniform(-0.3, 0.3, size=3) if rpy_offsets else np.zeros(3)
        if k in prismatic:
            kind, axis, limits = "prismatic", "0 0 1", (0.0, 0.3 * lengths[k])
        else:
            axis = "0 0 1" if k == 0 else ("0 1 0" if k % 2 else "1 0 0")
            kind, limits = "revolute", (-2.8, 2.8)
        parts.append(
            f'<joint name="joint{k + 1}" type="{kind}"><parent link="{parent}"/>'
            f'<child link="{link}"/><origin xyz="0 0 {offset:.6f}" '
            f'rpy="{rpy[0]:.6f} {rpy[1]:.6f} {rpy[2]:.6f}"/><axis xyz="{axis}"/>'
            f'<limit lower="{limits[0]:.6f}" upper="{limits[1]:.6f}" effort="200" '
            'velocity="5"/></joint>'
        )
        parts.append(
            f'<link name="{link}">{_inertial(lengths[k], LINK_RADIUS)}'
            f"{_visual(lengths[k], LINK_RADIUS)}</link>"
        )
        parent, offset = link, float(lengths[k])
    parts.append(
        f'<joint name="tip_joint" type="fixed"><parent link="{parent}"/><child link="tip"/>'
        f'<origin xyz="0 0 {offset:.6f}" rpy="0 0 0"/></joint><link name="tip"/>'
    )
    parts.append("</robot>")
    return "\n".join(parts) + "\n"


def planar_arm_urdf(
    lengths: Collection[float] = (0.4, 0.35, 0.3),
    *,
    limit: float = 2.8,
    collision: bool = True,
    radius: float = LINK_RADIUS,
) -> str:
    """URDF text of a planar arm: revolute joints about z, links along x, a tip frame ``tip``.

    Every link is a uniform aluminium cylinder of the given length lying along its x axis in
    the plane z = 0 (its visual and, with ``collision``, its ``<collision>`` geometry), so
    links two or more joints apart collide where the arm folds onto itself; the base carries a
    post of radius 2 × ``radius`` at the origin (``<collision>`` too), which the second link
    and beyond hit when they fold back over it. Gravity along z does no work on it.

    Args:
        lengths: the link lengths [m] (one per joint, at least one).
        limit: each joint's limits are ±limit [rad].
        collision: give the links and the base ``<collision>`` geometry.
        radius: the links' radius [m].

    Raises:
        ValueError: no link, or a length or radius that is not > 0.
    """
    sizes = [float(length) for length in lengths]
    if not sizes or min(sizes) <= 0.0 or radius <= 0.0:
        raise ValueError(f"give at least one link length > 0 and a radius > 0, got {sizes}")
    post = f'<geometry><cylinder radius="{2 * radius:.4f}" length="{4 * radius:.4f}"/></geometry>'
    parts = [
        f'<robot name="planar_{len(sizes)}link">',
        f'<link name="base_link"><visual>{post}</visual>'
        + (f"<collision>{post}</collision>" if collision else "")
        + "</link>",
    ]
    parent, offset = "base_link", 0.0
    for k, length in enumerate(sizes):
        link = f"link{k + 1}"
        mass = DENSITY * np.pi * radius**2 * length
        across = mass * (3 * radius**2 + length**2) / 12.0
        along = mass * radius**2 / 2.0
        shape = (
            f'<origin xyz="{length / 2:.6f} 0 0" rpy="0 1.5707963267948966 0"/><geometry>'
            f'<cylinder radius="{radius:.4f}" length="{length:.6f}"/></geometry>'
        )
        parts.append(
            f'<joint name="joint{k + 1}" type="revolute"><parent link="{parent}"/>'
            f'<child link="{link}"/><origin xyz="{offset:.6f} 0 0" rpy="0 0 0"/>'
            f'<axis xyz="0 0 1"/><limit lower="{-limit:.6f}" upper="{limit:.6f}" '
            'effort="200" velocity="5"/></joint>'
        )
        parts.append(
            f'<link name="{link}"><inertial><origin xyz="{length / 2:.6f} 0 0" rpy="0 0 0"/>'
            f'<mass value="{mass:.6f}"/><inertia ixx="{along:.6e}" ixy="0" ixz="0" '
            f'iyy="{across:.6e}" iyz="0" izz="{across:.6e}"/></inertial>'
            f"<visual>{shape}</visual>"
            + (f"<collision>{shape}</collision>" if collision else "")
            + "</link>"
        )
        parent, offset = link, length
    parts.append(
        f'<joint name="tip_joint" type="fixed"><parent link="{parent}"/><child link="tip"/>'
        f'<origin xyz="{offset:.6f} 0 0" rpy="0 0 0"/></joint><link name="tip"/>'
    )
    parts.append("</robot>")
    return "\n".join(parts) + "\n"
