r"""Symbolic derivation of the task map, its Jacobian and the kinematic regressor (sympy).

DESIGN.md section 2. The task position of a serial chain is built, tip to base, as

.. math::

    r_{K+1} = 0, \qquad
    r_k = p_k(\theta) + R_k\,\operatorname{Motion}_k(q_k)\, r_{k+1}, \qquad
    h(q, \theta) = S\, r_1,

where :math:`p_k` is joint ``k``'s origin translation (its nonzero components are the
kinematic parameters :math:`\theta_J`), :math:`R_k` its origin rotation and the motion a
rotation about (revolute) or a translation along (prismatic) its axis. Revolute angles enter
only through the symbols :math:`c_i = \cos q_i`, :math:`s_i = \sin q_i`, with the chain rule
:math:`\partial c_i/\partial q_i = -s_i`, :math:`\partial s_i/\partial q_i = c_i`.

To keep expressions small for long chains, :math:`h` is held as a *straight-line program*:
every intermediate vector entry becomes a symbol defined by a short sympy expression of
earlier symbols (identical expressions share one symbol: common subexpressions are
eliminated as the program is built). Differentiation is sympy's, applied to each short
expression and chained through the program:

- forward mode (a tangent along a direction) gives :math:`\dot h = \hat J(q,\theta)\dot q`
  and :math:`\tfrac{d}{dt}\hat J` along :math:`(\dot q, \dot\theta)`;
- reverse mode (adjoints of one output) gives the rows of :math:`\hat J = \partial h/\partial q`,
  of :math:`Y_J = \partial(\hat J\dot q)/\partial\theta` and of the position regressor
  :math:`Y_h = \partial h/\partial\theta`.

:math:`h` is affine in the translations (each :math:`p_k` enters the recursion once, times a
product of rotations), so

.. math::

    h(q, \theta) = Y_h(q)\,\theta + h_0(q), \qquad
    \frac{d}{dt} Y_h(q) = Y_J(q, \dot q), \qquad \frac{d}{dt} h_0(q) = Y_0(q, \dot q),

with :math:`h_0` the position at :math:`\theta = 0` (dropped or known translations at their
values); :func:`derive` checks symbolically that :math:`Y_h` reaches no :math:`\theta` symbol.

Reverse mode over the tip-to-base recursion costs a few times the position itself per task
axis, so the generated code grows linearly with the number of joints.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import sympy as sp

from rled_control.errors import RLEDControlError
from rled_control.kinematics.chain import COMPONENTS, ChainJoint, SerialChain, axis_rotation, snap


class DerivationError(RLEDControlError, RuntimeError):
    """A symbolic check of the derivation failed (an internal error, please report it)."""


def number(value: float) -> sp.Expr:
    """A sympy number for a float, exact for 0 and ±1 so that they simplify away."""
    if value == 0.0:
        return sp.S.Zero
    if value == 1.0:
        return sp.S.One
    if value == -1.0:
        return sp.S.NegativeOne
    return sp.Float(value)


def _is_trivial(expr: sp.Expr) -> bool:
    """Whether an expression is cheaper inlined than given its own symbol."""
    if expr.is_Number or expr.is_Symbol:
        return True
    return bool(
        expr.is_Mul and len(expr.args) == 2 and expr.args[0].is_Number and expr.args[1].is_Symbol
    )


class Program:
    """A straight-line program: symbols defined, in order, by short sympy expressions.

    Leaves (inputs: joint coordinates, their cosines and sines, velocities, parameters) are
    plain symbols that no assignment defines.
    """

    def __init__(self) -> None:
        self.assignments: list[tuple[sp.Symbol, sp.Expr]] = []
        self._by_expression: dict[sp.Expr, sp.Symbol] = {}
        self._index: dict[sp.Symbol, int] = {}
        self._arguments: dict[sp.Symbol, tuple[sp.Symbol, ...]] = {}
        self._partials: dict[tuple[sp.Symbol, sp.Symbol], sp.Expr] = {}

    def define(self, expr: sp.Expr) -> sp.Expr:
        """Give ``expr`` a symbol (reusing one defined by the same expression) and return it.

        Numbers, symbols and number·symbol are returned unchanged (inlined where used).
        """
        expr = sp.sympify(expr)
        if _is_trivial(expr):
            return expr
        existing = self._by_expression.get(expr)
        if existing is not None:
            return existing
        symbol = sp.Symbol(f"x{len(self.assignments)}")
        self._index[symbol] = len(self.assignments)
        self.assignments.append((symbol, expr))
        self._by_expression[expr] = symbol
        self._arguments[symbol] = tuple(sorted(expr.free_symbols, key=str))
        return symbol

    def is_defined(self, symbol: sp.Basic) -> bool:
        """Whether ``symbol`` is an intermediate of this program (not a leaf)."""
        return symbol in self._index

    def partial(self, symbol: sp.Symbol, argument: sp.Symbol) -> sp.Expr:
        """∂(definition of ``symbol``)/∂``argument``, by sympy, memoised."""
        key = (symbol, argument)
        value = self._partials.get(key)
        if value is None:
            value = self.assignments[self._index[symbol]][1].diff(argument)
            self._partials[key] = value
        return value

    def closure(self, outputs: Iterable[sp.Expr]) -> list[int]:
        """Indices, in program order, of the assignments the outputs depend on."""
        needed: set[int] = set()
        stack = [s for expr in outputs for s in sp.sympify(expr).free_symbols if s in self._index]
        while stack:
            symbol = stack.pop()
            index = self._index[symbol]
            if index in needed:
                continue
            needed.add(index)
            stack.extend(a for a in self._arguments[symbol] if a in self._index)
        return sorted(needed)

    def leaves(self, outputs: Iterable[sp.Expr]) -> set[sp.Symbol]:
        """The leaf symbols the outputs depend on."""
        outputs = [sp.sympify(e) for e in outputs]
        found: set[sp.Symbol] = {s for e in outputs for s in e.free_symbols if s not in self._index}
        for index in self.closure(outputs):
            symbol = self.assignments[index][0]
            found.update(a for a in self._arguments[symbol] if a not in self._index)
        return found

    def inline(self, expr: sp.Expr) -> sp.Expr:
        """``expr`` with every intermediate replaced by its definition (small programs only)."""
        expr = sp.sympify(expr)
        for index in reversed(self.closure([expr])):
            symbol, definition = self.assignments[index]
            expr = expr.xreplace({symbol: definition})
        return expr

    def jvp(
        self, outputs: Sequence[sp.Expr], tangents: Mapping[sp.Symbol, sp.Expr]
    ) -> list[sp.Expr]:
        r"""Forward mode: the derivative of each output along the leaf tangents given.

        ``tangents`` maps leaf symbols to their time derivative (leaves not named are
        constant); the result is :math:`\sum_x \partial(\text{output})/\partial x\,\dot x`.
        """
        outputs = [self.define(e) for e in outputs]
        tangent: dict[sp.Symbol, sp.Expr] = {k: v for k, v in tangents.items() if v != 0}
        for index in self.closure(outputs):
            symbol = self.assignments[index][0]
            terms = [
                self.partial(symbol, a) * tangent[a]
                for a in self._arguments[symbol]
                if a in tangent
            ]
            if terms:
                value = self.define(sp.Add(*terms))
                if value != 0:
                    tangent[symbol] = value
        result = []
        for expr in outputs:
            terms = [expr.diff(a) * tangent[a] for a in expr.free_symbols if a in tangent]
            result.append(self.define(sp.Add(*terms)))
        return result

    def gradient(self, output: sp.Expr, wrt: Sequence[sp.Symbol]) -> list[sp.Expr]:
        """Reverse mode: ∂output/∂leaf for each leaf in ``wrt`` (other leaves held fixed)."""
        output = self.define(output)
        adjoint: dict[sp.Symbol, list[sp.Expr]] = {}
        for a in output.free_symbols:
            adjoint.setdefault(a, []).append(output.diff(a))
        for index in reversed(self.closure([output])):
            symbol = self.assignments[index][0]
            contributions = adjoint.pop(symbol, None)
            if not contributions:
                continue
            bar = self.define(sp.Add(*contributions))
            if bar == 0:
                continue
            for a in self._arguments[symbol]:
                adjoint.setdefault(a, []).append(bar * self.partial(symbol, a))
        return [self.define(sp.Add(*adjoint.get(x, []))) for x in wrt]


@dataclass(frozen=True)
class ChainSymbols:
    """The leaf symbols of a chain's program.

    Attributes:
        q: joint coordinates ``q0 …`` (one per joint-vector entry).
        qd: joint velocities ``qd0 …``.
        cos: ``c_i`` for revolute joints on the path, else ``None``.
        sin: ``s_i`` for revolute joints on the path, else ``None``.
        theta: one symbol per candidate parameter ``t0 …``.
        theta_dot: their rates ``td0 …``.
    """

    q: tuple[sp.Symbol, ...]
    qd: tuple[sp.Symbol, ...]
    cos: tuple[sp.Symbol | None, ...]
    sin: tuple[sp.Symbol | None, ...]
    theta: tuple[sp.Symbol, ...]
    theta_dot: tuple[sp.Symbol, ...]

    @staticmethod
    def create(chain: SerialChain, parameter_count: int) -> ChainSymbols:
        """Symbols for ``chain`` with ``parameter_count`` parameters."""
        revolute = {j.index for j in chain.joints if j.motion == "revolute"}
        n = chain.n
        return ChainSymbols(
            q=tuple(sp.Symbol(f"q{i}") for i in range(n)),
            qd=tuple(sp.Symbol(f"qd{i}") for i in range(n)),
            cos=tuple(sp.Symbol(f"c{i}") if i in revolute else None for i in range(n)),
            sin=tuple(sp.Symbol(f"s{i}") if i in revolute else None for i in range(n)),
            theta=tuple(sp.Symbol(f"t{k}") for k in range(parameter_count)),
            theta_dot=tuple(sp.Symbol(f"td{k}") for k in range(parameter_count)),
        )

    def time_derivatives(self) -> dict[sp.Symbol, sp.Expr]:
        """d/dt of the joint leaves: q̇, and −s q̇, c q̇ for the cosines and sines."""
        tangent: dict[sp.Symbol, sp.Expr] = {}
        for i, (q, qd) in enumerate(zip(self.q, self.qd, strict=True)):
            tangent[q] = qd
            c, s = self.cos[i], self.sin[i]
            if c is not None and s is not None:
                tangent[c] = -s * qd
                tangent[s] = c * qd
        return tangent


def _rotate(
    program: Program, axis: Sequence[float], c: sp.Expr, s: sp.Expr, r: Sequence[sp.Expr]
) -> list[sp.Expr]:
    r"""Rodrigues, :math:`v = c\,r + s\,(u \times r) + (1 - c)(u \cdot r)\,u`, entry by entry."""
    u = [number(a) for a in axis]
    cross = [
        program.define(u[1] * r[2] - u[2] * r[1]),
        program.define(u[2] * r[0] - u[0] * r[2]),
        program.define(u[0] * r[1] - u[1] * r[0]),
    ]
    dot = program.define(u[0] * r[0] + u[1] * r[1] + u[2] * r[2])
    aligned = sum(1 for a in axis if a != 0.0) == 1
    along = dot - c * dot if aligned else program.define(dot - c * dot)
    return [program.define(c * r[i] + s * cross[i] + u[i] * along) for i in range(3)]


def _coordinate(joint: ChainJoint) -> int:
    if joint.index is None:
        raise DerivationError(f"moving joint '{joint.name}' has no joint-vector entry")
    return joint.index


def _motion(
    program: Program, joint: ChainJoint, symbols: ChainSymbols, r: Sequence[sp.Expr]
) -> list[sp.Expr]:
    """The joint's motion applied to ``r`` (the vector from its frame to the tip)."""
    if joint.motion == "revolute":
        index = _coordinate(joint)
        c, s = symbols.cos[index], symbols.sin[index]
        if c is None or s is None:
            raise DerivationError(f"revolute joint '{joint.name}' has no cos/sin symbols")
        return _rotate(program, joint.axis, c, s, r)
    if joint.motion == "prismatic":
        q = symbols.q[_coordinate(joint)]
        return [program.define(r[i] + number(joint.axis[i]) * q) for i in range(3)]
    if joint.locked_value is None:
        return list(r)
    if joint.urdf_type == "prismatic":
        return [program.define(r[i] + number(joint.axis[i] * joint.locked_value)) for i in range(3)]
    rotation = snap(axis_rotation(joint.axis, joint.locked_value))
    return [
        program.define(sum((number(rotation[i, j]) * r[j] for j in range(3)), sp.S.Zero))
        for i in range(3)
    ]


def position_program(
    program: Program,
    chain: SerialChain,
    symbols: ChainSymbols,
    translation: Mapping[str, sp.Expr],
) -> list[sp.Expr]:
    """The base-frame tip position (3,) of ``chain`` as program outputs.

    Args:
        program: the program to extend.
        chain: the serial chain.
        symbols: its leaf symbols.
        translation: ``<joint>.x|y|z`` → expression for that origin component; components not
            named keep their URDF value.
    """
    r: list[sp.Expr] = [sp.S.Zero, sp.S.Zero, sp.S.Zero]
    for joint in reversed(chain.joints):
        v = _motion(program, joint, symbols, r)
        p = [
            translation.get(f"{joint.name}.{axis}", number(value))
            for axis, value in zip(COMPONENTS, joint.origin_xyz, strict=True)
        ]
        rotation = joint.origin_rotation
        r = [
            program.define(p[i] + sum((number(rotation[i][j]) * v[j] for j in range(3)), sp.S.Zero))
            for i in range(3)
        ]
    return r


@dataclass(frozen=True)
class Derivation:
    """The symbolic results for one chain and candidate parameter set.

    Attributes:
        program: the straight-line program holding every expression below.
        symbols: the leaf symbols.
        position: h(q, θ) on the task axes, (m,).
        jacobian: Ĵ(q, θ) = ∂h/∂q, (m, n) row-major.
        velocity: Ĵ(q, θ) q̇ by forward mode, (m,).
        regressor: Y_J = ∂(Ĵ q̇)/∂θ, (m, l) row-major, one column per candidate.
        jacobian_dot: d/dt Ĵ along (q̇, θ̇), (m, n) row-major.
        position_regressor: Y_h = ∂h/∂θ, (m, l) row-major, one column per candidate; free
            of θ (h is affine in θ).
    """

    program: Program
    symbols: ChainSymbols
    position: tuple[sp.Expr, ...]
    jacobian: tuple[sp.Expr, ...]
    velocity: tuple[sp.Expr, ...]
    regressor: tuple[sp.Expr, ...]
    jacobian_dot: tuple[sp.Expr, ...]
    position_regressor: tuple[sp.Expr, ...]


def derive(chain: SerialChain, candidates: Sequence[str]) -> Derivation:
    """Derive h, Ĵ, Ĵq̇, Y_J, dĴ/dt and Y_h symbolically for ``chain``.

    Args:
        chain: the serial chain.
        candidates: the parameter names ``<joint>.x|y|z`` (each becomes a symbol).

    Raises:
        DerivationError: Y_J or Y_h depends on θ (a bug: the chain is linear in its
            translations).
    """
    program = Program()
    symbols = ChainSymbols.create(chain, len(candidates))
    theta = dict(zip(candidates, symbols.theta, strict=True))
    full = position_program(program, chain, symbols, theta)
    axes = chain.task_axis_indices
    position = [program.define(full[a]) for a in axes]

    joint_leaves: list[sp.Symbol] = []
    for i in range(chain.n):
        c, s = symbols.cos[i], symbols.sin[i]
        joint_leaves.extend([symbols.q[i]] + ([c, s] if c is not None and s is not None else []))
    jacobian: list[sp.Expr] = []
    for h in position:
        grad = dict(zip(joint_leaves, program.gradient(h, joint_leaves), strict=True))
        for i in range(chain.n):
            c, s = symbols.cos[i], symbols.sin[i]
            entry = grad[symbols.q[i]]
            if c is not None and s is not None:
                entry = entry + c * grad[s] - s * grad[c]
            jacobian.append(program.define(entry))

    rates = symbols.time_derivatives()
    velocity = program.jvp(position, rates)
    regressor: list[sp.Expr] = []
    for v in velocity:
        regressor.extend(program.gradient(v, symbols.theta))

    rates_with_theta = dict(rates)
    rates_with_theta.update(zip(symbols.theta, symbols.theta_dot, strict=True))
    jacobian_dot = program.jvp(jacobian, rates_with_theta)

    position_regressor: list[sp.Expr] = []
    for h in position:
        position_regressor.extend(program.gradient(h, symbols.theta))

    theta_leaves = set(symbols.theta) | set(symbols.theta_dot)
    for name, outputs in (("Y_J", regressor), ("Y_h", position_regressor)):
        leaked = sorted(str(s) for s in program.leaves(outputs) & theta_leaves)
        if leaked:
            raise DerivationError(f"the regressor {name} depends on the parameters {leaked}")
    return Derivation(
        program=program,
        symbols=symbols,
        position=tuple(position),
        jacobian=tuple(jacobian),
        velocity=tuple(velocity),
        regressor=tuple(regressor),
        jacobian_dot=tuple(jacobian_dot),
        position_regressor=tuple(position_regressor),
    )


def derive_free_position(
    derivation: Derivation,
    chain: SerialChain,
    candidates: Sequence[str],
    known: Mapping[str, float],
) -> tuple[sp.Expr, ...]:
    r"""h₀(q): the part of h free of the parameters, :math:`h` at θ = 0.

    .. math:: h(q, \theta) = Y_h(q)\,\theta + h_0(q)

    Args:
        derivation: the derivation to extend (its program and symbols are reused).
        chain: the serial chain.
        candidates: every candidate parameter name.
        known: candidates that are not parameters after all (dropped), with their values [m];
            they enter h₀ at these values.

    Raises:
        DerivationError: h₀ depends on θ (a bug).
    """
    program, symbols = derivation.program, derivation.symbols
    translation = {name: number(known.get(name, 0.0)) for name in candidates}
    full = position_program(program, chain, symbols, translation)
    free = [program.define(full[a]) for a in chain.task_axis_indices]
    leaked = program.leaves(free) & (set(symbols.theta) | set(symbols.theta_dot))
    if leaked:
        raise DerivationError(f"h0 depends on the parameters {sorted(str(s) for s in leaked)}")
    return tuple(free)


def derive_free_velocity(
    derivation: Derivation,
    chain: SerialChain,
    candidates: Sequence[str],
    known: Mapping[str, float],
) -> tuple[sp.Expr, ...]:
    r"""Y₀(q, q̇): the part of Ĵq̇ free of the parameters, :math:`\dot h_0` (ḣ at θ = 0).

    Args:
        derivation: the derivation to extend (its program and symbols are reused).
        chain: the serial chain.
        candidates: every candidate parameter name.
        known: candidates that are not parameters after all (dropped), with their values [m].
    """
    program, symbols = derivation.program, derivation.symbols
    free_position = derive_free_position(derivation, chain, candidates, known)
    free = program.jvp(free_position, symbols.time_derivatives())
    leaked = program.leaves(free) & (set(symbols.theta) | set(symbols.theta_dot))
    if leaked:
        raise DerivationError(f"Y0 depends on the parameters {sorted(str(s) for s in leaked)}")
    return tuple(free)
