"""First-order (descriptor) form of linear equations and symbolic realizations
of transfer functions: the route from Eq 22 plus actuators (Eq 23),
turbulence (Eq 24) and sensors (Eq 25) to state-space matrices.

The descriptor form ``E ẋ = F x + G u``, ``y = C x + C_ẋ ẋ + D u`` keeps the
mass matrix in E: the generated code solves for ẋ numerically, so no
symbolic matrix is ever inverted.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import sympy as sp

from bact_symbolic.symbolic.coefficients import NotAffineError, affine_coefficients
from bact_symbolic.symbolic.kinematics import Signal


@dataclass(frozen=True)
class Realization:
    """A state realization of a transfer function from ``input`` to an output.

    ``derivatives`` holds the state equations ẋ_k = f_k(x, u); ``output`` the
    output y(x, u); ``output_rate`` ẏ(x, u); ``output_acceleration`` ÿ(x, u)
    where the realization allows it (None otherwise)."""

    states: tuple[sp.Symbol, ...]
    derivatives: tuple[sp.Expr, ...]
    output: sp.Expr
    output_rate: sp.Expr | None
    output_acceleration: sp.Expr | None


def realize(
    transfer_function: sp.Expr,
    s: sp.Symbol,
    input_symbol: sp.Symbol,
    state_names: Sequence[str],
    time_scale: sp.Expr | None = None,
) -> Realization:
    """Realize a proper rational transfer function y/u = N(s)/D(s).

    With a constant numerator the states are the output and its derivatives
    (y, ẏ, …), so that an actuator's states are the surface angle and rate.
    Otherwise the controllable canonical form is used, with a feedthrough
    d = N_n/D_n when N and D have the same degree. With a ``time_scale`` T
    the form is that of N/D in σ = sT (its derivatives in t/T, each state
    equation divided by T): a function of sT, such as a Padé delay, then has
    entries of order 1/T rather than up to T^-n.
    """
    if time_scale is not None:
        sigma = sp.Dummy("sigma")
        scaled = realize(transfer_function.subs(s, sigma / time_scale), sigma, input_symbol, state_names)
        derivatives = tuple(sp.expand(v / time_scale) for v in scaled.derivatives)
        rate, acceleration = scaled.output_rate, scaled.output_acceleration
        rate = None if rate is None else sp.expand(rate / time_scale)
        acceleration = None if acceleration is None else sp.expand(acceleration / time_scale**2)
        return Realization(scaled.states, derivatives, scaled.output, rate, acceleration)
    numerator, denominator = sp.fraction(sp.together(transfer_function))
    den = sp.Poly(sp.expand(denominator), s)
    num = sp.Poly(sp.expand(numerator), s)
    order = den.degree()
    if num.degree() > order:
        raise ValueError("transfer function must be proper")
    if len(state_names) != order:
        raise ValueError(f"need {order} state names, got {len(state_names)}")
    states = tuple(sp.Symbol(name, real=True) for name in state_names)
    lead = den.coeff_monomial(s**order)
    a = [sp.cancel(den.coeff_monomial(s**k) / lead) for k in range(order)]
    feedthrough = sp.cancel(num.coeff_monomial(s**order) / lead)
    # N/D = d + (N − d D)/D: b_k are the coefficients of the strictly proper part
    b = [sp.cancel(num.coeff_monomial(s**k) / lead - feedthrough * a[k]) for k in range(order)]
    if num.degree() == 0:
        # States y, ẏ, …: y⁽ⁿ⁾ = b₀ u − Σ a_k y⁽ᵏ⁾
        highest = b[0] * input_symbol - sum(a[k] * states[k] for k in range(order))
        derivatives = (*states[1:], highest)
        rate = derivatives[0]
        acceleration = derivatives[1] if order >= 2 else None
        return Realization(states, derivatives, states[0], rate, acceleration)
    # Controllable canonical form: D(s) z = u, y = N(s) z
    highest = input_symbol - sum(a[k] * states[k] for k in range(order))
    derivatives = (*states[1:], highest)
    output = sp.expand(sum(b[k] * states[k] for k in range(order)) + feedthrough * input_symbol)
    rate = sp.expand(sum(b[k] * derivatives[k] for k in range(order))) if feedthrough == 0 else None
    return Realization(states, derivatives, output, rate, None)


@dataclass(frozen=True)
class Descriptor:
    """E ẋ = F x + G u, y = C x + C_dot ẋ + D u, all symbolic."""

    states: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    E: sp.Matrix
    F: sp.Matrix
    G: sp.Matrix
    C: sp.Matrix
    C_dot: sp.Matrix
    D: sp.Matrix

    implicit_rows: tuple[int, ...]

    def check_structure(self) -> None:
        """Explicit rows of E are unit rows; implicit rows (the mass block)
        touch only implicit columns, so ẋ = E⁻¹(F x + G u) needs one small
        numerical solve."""
        implicit = set(self.implicit_rows)
        for i in range(self.E.rows):
            for j in range(self.E.cols):
                if i in implicit:
                    if j not in implicit and self.E[i, j] != 0:
                        raise ValueError(f"E[{i}, {j}] couples an implicit row to an explicit state")
                elif self.E[i, j] != (1 if i == j else 0):
                    raise ValueError(f"explicit row {i} of E is not a unit row")


def descriptor(
    coordinates: Sequence[Signal],
    mechanical: sp.Matrix,
    explicit: Sequence[tuple[sp.Symbol, sp.Expr]],
    inputs: Sequence[sp.Symbol],
    outputs: Sequence[tuple[str, sp.Expr]],
) -> Descriptor:
    """Assemble the descriptor form.

    States are ``[q̇…, q…, explicit…]``. ``mechanical`` rows r(q̈, x, u) = 0
    are linear (second-order equations of the coordinates); ``explicit`` pairs
    give ẋ = f(x, u) for further states (actuators, filters, lags). Outputs
    may use q̈.
    """
    rates = [c.rate for c in coordinates]
    values = [c.value for c in coordinates]
    extra = [state for state, _ in explicit]
    states = rates + values + extra
    derivative_symbols = (
        [c.acceleration for c in coordinates] + rates + [sp.Symbol(f"{x.name}__derivative", real=True) for x in extra]
    )
    n, nq, nu = len(states), len(coordinates), len(inputs)
    E, F, G = sp.zeros(n, n), sp.zeros(n, n), sp.zeros(n, nu)
    x_and_u = [*states, *inputs]
    accelerations = [c.acceleration for c in coordinates]
    try:
        mechanical_jacobian, constant = affine_coefficients(mechanical, [*accelerations, *x_and_u])
    except NotAffineError as error:
        raise ValueError(f"mechanical rows are not linear in accelerations, states and inputs: {error}") from None
    if constant != sp.zeros(nq, 1):
        raise ValueError("mechanical rows are not linear in accelerations, states and inputs")
    E[:nq, :nq] = mechanical_jacobian[:, :nq]
    F[:nq, :] = -mechanical_jacobian[:, nq : nq + n]
    G[:nq, :] = -mechanical_jacobian[:, nq + n :]
    for i in range(nq):
        E[nq + i, nq + i] = 1
        F[nq + i, i] = 1
    for k, (state, rhs) in enumerate(explicit):
        row = 2 * nq + k
        E[row, row] = 1
        try:
            jacobian, constant = affine_coefficients(sp.Matrix([rhs]), x_and_u)
        except NotAffineError as error:
            raise ValueError(f"the equation of state {state} is not linear: {error}") from None
        if constant[0] != 0:
            raise ValueError(f"the equation of state {state} has a constant term: {constant[0]}")
        F[row, :] = jacobian[:, :n]
        G[row, :] = jacobian[:, n:]
    y = sp.Matrix([expr for _, expr in outputs])
    if outputs:
        # The rates are states and also derivatives of the values: an output
        # term in a rate counts in C and in C_dot alike (as ∂y/∂x and ∂y/∂ẋ).
        try:
            output_jacobian, _ = affine_coefficients(y, x_and_u)
            C_dot, _ = affine_coefficients(y, derivative_symbols)
        except NotAffineError as error:
            raise ValueError(f"outputs are not linear: {error}") from None
        C, D = output_jacobian[:, :n], output_jacobian[:, n:]
    else:
        C, C_dot, D = sp.zeros(0, n), sp.zeros(0, n), sp.zeros(0, nu)
    result = Descriptor(
        tuple(s.name for s in states),
        tuple(s.name for s in inputs),
        tuple(name for name, _ in outputs),
        E, F, G, C, C_dot, D,
        tuple(range(nq)),
    )  # fmt: skip
    result.check_structure()
    return result


def coupled_states(form: Descriptor, seeds: Sequence[str], varying: sp.Symbol) -> tuple[str, ...]:
    """The states whose dynamics can change with ``varying`` (e.g. the dynamic
    pressure): the smallest set S containing ``seeds`` that no state outside it
    depends on (E and F are zero from S's columns into the other rows), so the
    state matrix is block triangular and its eigenvalues are those of the S
    block and of the rest. If the rest still depends on ``varying``, S is every
    state (no shortcut holds). In state order."""
    index = {name: k for k, name in enumerate(form.states)}
    inside = {index[name] for name in seeds}
    grown = True
    while grown:
        grown = False
        for row in range(len(form.states)):
            if row in inside:
                continue
            if any(form.F[row, col] != 0 or form.E[row, col] != 0 for col in inside):
                inside.add(row)
                grown = True
    outside = [k for k in range(len(form.states)) if k not in inside]
    rest = [form.F[i, j] for i in outside for j in outside] + [form.E[i, j] for i in outside for j in outside]
    if any(entry.has(varying) for entry in rest):
        return form.states
    return tuple(name for k, name in enumerate(form.states) if k in inside)


def reached_states(form: Descriptor, input_name: str) -> tuple[int, ...]:
    """Indices of the states an input can move, from the structure of the
    descriptor: those it drives (G), and every state whose row depends (E or
    F) on a reached one. The others stay at zero whatever the parameter
    values (a superset of what a numeric test finds: entries may vanish at
    some values, e.g. aerodynamic terms at q̄ = 0)."""
    column = form.inputs.index(input_name)
    reached = {i for i in range(len(form.states)) if form.G[i, column] != 0}
    grown = True
    while grown:
        grown = False
        for row in range(len(form.states)):
            if row not in reached and any(form.F[row, j] != 0 or form.E[row, j] != 0 for j in reached):
                reached.add(row)
                grown = True
    return tuple(sorted(reached))
