r"""A regressor's code built afresh: derive, test identifiability, generate and self-test.

:func:`build_payload` derives the chain's task map, Jacobian, regressor and their
parameter-free parts symbolically (:mod:`rled_control.kinematics.symbolic`), keeps the
identifiable parameters (:mod:`rled_control.kinematics.identify`), emits Python and C code for
them (:mod:`rled_control.kinematics.codegen`) and checks the generated Python on a seeded
sample (:math:`\hat J\dot q = Y_J\theta + Y_0`, :math:`h = Y_h\theta + h_0`); the result is the
payload of a cache entry, with the reference values :mod:`rled_control.kinematics.cache` checks
every later load against (:func:`evaluate_all`).
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from rled_control.kinematics import codegen
from rled_control.kinematics.chain import SerialChain

__all__ = ["build_payload", "evaluate_all"]

Array = np.ndarray


def evaluate_all(
    kernels: codegen.PythonKernels | codegen.CKernels,
    inputs: Mapping[str, Array],
    m: int,
    n: int,
    l: int,  # noqa: E741
) -> dict[str, Array]:
    """Every generated function on one input sample (q, q̇, θ, θ̇), by name."""
    q, qd, th, thd = inputs["q"], inputs["qd"], inputs["theta"], inputs["theta_dot"]
    return {
        "position": kernels("position", (m,), q, th),
        "jacobian": kernels("jacobian", (m, n), q, th),
        "regressor": kernels("regressor", (m, l), q, qd),
        "free_velocity": kernels("free_velocity", (m,), q, qd),
        "jacobian_dot": kernels("jacobian_dot", (m, n), q, qd, th, thd),
        "position_regressor": kernels("position_regressor", (m, l), q),
        "free_position": kernels("free_position", (m,), q),
    }


def build_payload(
    chain: SerialChain, candidates: Sequence[str], nominal: Sequence[float]
) -> dict[str, Any]:
    """Derive, test identifiability, and generate code; the payload of a cache entry."""
    from rled_control.kinematics import identify, symbolic

    started = time.perf_counter()
    derivation = symbolic.derive(chain, candidates)
    symbolic_seconds = time.perf_counter() - started

    started = time.perf_counter()
    result = identify.identify(derivation, chain, candidates)
    kept = result.kept
    dropped_values = {candidates[k]: nominal[k] for k in range(len(candidates)) if k not in kept}
    free_velocity = symbolic.derive_free_velocity(derivation, chain, candidates, dropped_values)
    free_position = symbolic.derive_free_position(derivation, chain, candidates, dropped_values)
    symbols = derivation.symbols
    m, n, total = chain.m, chain.n, len(candidates)
    theta_kept = [symbols.theta[k] for k in kept]
    theta_dot_kept = [symbols.theta_dot[k] for k in kept]
    constants = {symbols.theta[k]: nominal[k] for k in range(total) if k not in kept}
    constants.update({symbols.theta_dot[k]: 0.0 for k in range(total) if k not in kept})
    regressor = [derivation.regressor[r * total + k] for r in range(m) for k in kept]
    position_regressor = [
        derivation.position_regressor[r * total + k] for r in range(m) for k in kept
    ]
    specs = [
        codegen.FunctionSpec(
            "position", {"q": symbols.q, "th": theta_kept}, constants, derivation.position, (m,)
        ),
        codegen.FunctionSpec(
            "jacobian", {"q": symbols.q, "th": theta_kept}, constants, derivation.jacobian, (m, n)
        ),
        codegen.FunctionSpec(
            "regressor", {"q": symbols.q, "qd": symbols.qd}, constants, regressor, (m, len(kept))
        ),
        codegen.FunctionSpec(
            "free_velocity", {"q": symbols.q, "qd": symbols.qd}, constants, free_velocity, (m,)
        ),
        codegen.FunctionSpec(
            "jacobian_dot",
            {"q": symbols.q, "qd": symbols.qd, "th": theta_kept, "thd": theta_dot_kept},
            constants,
            derivation.jacobian_dot,
            (m, n),
        ),
        codegen.FunctionSpec(
            "position_regressor", {"q": symbols.q}, constants, position_regressor, (m, len(kept))
        ),
        codegen.FunctionSpec("free_position", {"q": symbols.q}, constants, free_position, (m,)),
    ]
    python_source = codegen.emit_python(derivation.program, specs)
    c_source_body = codegen.emit_c(derivation.program, specs, "MODULE_NAME")
    module_name = "rled_kinematics_" + codegen.sha256_text(c_source_body)[:24]
    c_source = c_source_body.replace("MODULE_NAME", module_name)
    python_kernels = codegen.PythonKernels(python_source)

    rng = np.random.default_rng(20240607)
    names = [candidates[k] for k in kept]
    theta = np.array([nominal[k] for k in kept]) + 0.05 * rng.standard_normal(len(kept))
    inputs = {
        "q": rng.uniform(-np.pi, np.pi, n),
        "qd": rng.standard_normal(n),
        "theta": theta,
        "theta_dot": rng.standard_normal(len(kept)),
    }
    outputs = evaluate_all(python_kernels, inputs, m, n, len(kept))
    velocity = outputs["jacobian"] @ inputs["qd"]
    affine = outputs["regressor"] @ inputs["theta"] + outputs["free_velocity"]
    if not np.allclose(velocity, affine, rtol=1e-9, atol=1e-9):
        raise symbolic.DerivationError(
            f"J q̇ = {velocity} but Y θ + Y0 = {affine} on the self-test sample"
        )
    position_affine = outputs["position_regressor"] @ inputs["theta"] + outputs["free_position"]
    if not np.allclose(outputs["position"], position_affine, rtol=1e-9, atol=1e-9):
        raise symbolic.DerivationError(
            f"h = {outputs['position']} but Y_h θ + h0 = {position_affine} on the self-test sample"
        )
    codegen_seconds = time.perf_counter() - started
    return {
        "names": names,
        "candidates": list(candidates),
        "theta_nominal": [nominal[k] for k in kept],
        "dropped": [candidates[k] for k in range(total) if k not in kept],
        "merged": [list(group) for group in result.merged],
        "rank": result.rank,
        "joint_names": list(chain.joint_names),
        "task_axes": chain.task_axes,
        "tip": chain.tip,
        "n": n,
        "m": m,
        "assignments": len(derivation.program.assignments),
        "python_source": python_source,
        "c_source": c_source,
        "c_module": module_name,
        "library_sha256": None,
        "reference": {
            **{k: v.tolist() for k, v in inputs.items()},
            "outputs": {k: v.ravel().tolist() for k, v in outputs.items()},
        },
        "timings": {"symbolic": symbolic_seconds, "codegen": codegen_seconds, "compile": 0.0},
    }
