r"""Which kinematic parameters the task velocity can identify.

A parameter :math:`\theta_k` is identifiable from :math:`\dot X = Y_J(q,\dot q)\theta + Y_0` only
if its column of :math:`Y_J` is not identically zero; two parameters whose columns coincide for
every :math:`(q, \dot q)` are identifiable only as a sum. Both are decided numerically on
seeded random samples of :math:`(q, \dot q)`, with the regressor's generated Python code: a
column is zero (or two columns are equal) if its largest entry (their largest difference) over
all samples is below :data:`TOLERANCE`. A
polynomial in :math:`\cos q_i, \sin q_i, q_i` that vanishes at many random points vanishes
identically, almost surely.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from rled_control.kinematics import codegen
from rled_control.kinematics.chain import SerialChain
from rled_control.kinematics.symbolic import Derivation

#: Entries below this (in the regressor's units, [m/s per m] at unit joint rates) are zero.
TOLERANCE = 1e-9


@dataclass(frozen=True)
class Identifiability:
    """Result of :func:`identify`.

    Attributes:
        kept: indices (into the candidates) of the parameters kept, in order.
        merged: groups of kept parameter names with identical columns.
        rank: numerical rank of the kept columns over the samples.
    """

    kept: tuple[int, ...]
    merged: tuple[tuple[str, ...], ...]
    rank: int


def identify(
    derivation: Derivation,
    chain: SerialChain,
    candidates: Sequence[str],
    samples: int | None = None,
    seed: int = 7,
) -> Identifiability:
    """Drop the candidates with zero regressor columns and find identical columns.

    Args:
        derivation: the symbolic derivation (its regressor has one column per candidate).
        chain: the chain.
        candidates: the candidate parameter names.
        samples: number of random (q, q̇) samples; by default enough rows for a rank test.
        seed: the random generator's seed (the result is deterministic).
    """
    total = len(candidates)
    if total == 0:
        return Identifiability(kept=(), merged=(), rank=0)
    m, n = chain.m, chain.n
    symbols = derivation.symbols
    spec = codegen.FunctionSpec(
        "regressor", {"q": symbols.q, "qd": symbols.qd}, {}, derivation.regressor, (m, total)
    )
    kernels = codegen.PythonKernels(codegen.emit_python(derivation.program, [spec]))
    count = samples if samples is not None else max(8, 2 * total // m + 4)
    rng = np.random.default_rng(seed)
    blocks = [
        kernels("regressor", (m, total), rng.uniform(-np.pi, np.pi, n), rng.standard_normal(n))
        for _ in range(count)
    ]
    stacked = np.vstack(blocks)
    magnitude = np.max(np.abs(stacked), axis=0)
    kept = tuple(k for k in range(total) if magnitude[k] > TOLERANCE)

    groups: list[list[int]] = []
    for k in kept:
        for group in groups:
            if np.max(np.abs(stacked[:, k] - stacked[:, group[0]])) <= TOLERANCE:
                group.append(k)
                break
        else:
            groups.append([k])
    merged = tuple(tuple(candidates[k] for k in group) for group in groups if len(group) > 1)
    rank = 0
    if kept:
        singular = np.linalg.svd(stacked[:, list(kept)], compute_uv=False)
        rank = int(np.sum(singular > TOLERANCE * max(1.0, float(singular[0])) * len(kept)))
    return Identifiability(kept=kept, merged=merged, rank=rank)
