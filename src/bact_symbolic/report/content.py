"""The derivation sections of the report: every equation printed from the
SymPy objects of ``derive()``, laid out for the page.

Each ``*_context`` function takes the derivation and a ``Typesetter`` and
returns what one section template needs. Rearrangements here are display
only (grouping terms, factoring a common g cos θ_T, replacing the Eq 1
expression of α by the symbol α); each is checked to reproduce the derived
object exactly, so the report cannot show something the derivation does not
contain.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence

import sympy as sp

from bact_symbolic.derivation.bact import Derivation
from bact_symbolic.report.latex import TAG_EM, TEXT_WIDTH_EM, Entry, ReportError, Row, Typesetter, latex_width
from bact_symbolic.symbolic.kinematics import TIME, rotation, to_plain

#: LaTeX of the symbols that ``derive()`` creates along the way (not in its
#: symbol tables), and of the report's own display symbols; by symbol name.
EXTRA_NAMES: dict[str, str] = {
    "t": "t",
    "x": "x",
    "y": "y",
    "b": "b",
    "c_minus": "c^{-}",
    "c_plus": "c^{+}",
    "x_p": "x_{p}",
    "virtual_h": r"\delta h",
    "virtual_theta": r"\delta\theta",
    "virtual_z": r"\delta z",
    "L": "L",
    "M_p": "M_{p}",
    "h_0": "h_{0}",
    "theta_0": r"\theta_{0}",
    "s": "s",
    "eta": r"\eta",
    "turbulence_1": "x_{w,1}",
    "turbulence_2": "x_{w,2}",
    "alpha": r"\alpha",
    "phi": r"\phi",
    "alpha_dot": r"\dot{\alpha}",
    "W_nc": r"\delta W_{\mathrm{nc}}",
}


def surface_names(d: Derivation) -> dict[str, str]:
    """LaTeX of the per-surface symbols ``derive()`` creates along the way, by symbol name."""
    names = {}
    for surface in d.system.surfaces:
        j, x = surface.name, surface.latex
        names |= {
            f"x_f_{j}": rf"x_{{f,{x}}}",
            f"c_f_{j}": rf"c_{{f,{x}}}",
            f"virtual_delta_{j}": rf"\delta\delta_{{{x}}}",
            f"delta_{j}_0": rf"\delta_{{{x},0}}",
            f"{j}_cmd": rf"\delta_{{c,{x}}}",
            f"{j}_actuator_input": rf"u_{{{x}}}",
            f"H_{j}": rf"H_{{{x}}}",
        }
    return names


def function_names(d: Derivation) -> dict[str, str]:
    return {"p": "p"} | {f"chi_{s.name}": rf"\chi_{{{s.latex}}}" for s in d.system.surfaces}


def body_latex(d: Derivation) -> dict[str, str]:
    return {"wing": r"\mathrm{wing}"} | {s.name: s.latex for s in d.system.surfaces}


def _accent(accent: str, latex: str) -> str:
    """``\\dot{\\delta}_{\\mathrm{TE}}`` rather than ``\\dot{\\delta_{\\mathrm{TE}}}``."""
    match = re.fullmatch(r"(\\?[A-Za-z]+)_(\{.*\})", latex)
    if match:
        return rf"\{accent}{{{match.group(1)}}}_{match.group(2)}"
    return rf"\{accent}{{{latex}}}"


def latex_names(d: Derivation) -> dict[str, str]:
    """Symbol name → LaTeX for every symbol the report prints."""
    names = {symbol.name: latex for symbol, latex in d.latex_names().items()}
    for signal in d.signals.all:
        names[signal.rate.name] = _accent("dot", signal.latex)
        names[signal.acceleration.name] = _accent("ddot", signal.latex)
    for name, latex in (EXTRA_NAMES | surface_names(d)).items():
        names.setdefault(name, latex)
    return names


def typesetter(d: Derivation) -> Typesetter:
    return Typesetter(latex_names(d), function_names(d))


def plain(d: Derivation, expr: sp.Expr | sp.MatrixBase) -> sp.Expr | sp.MatrixBase:
    """Time functions h(t), ḣ(t), … replaced by the plain symbols h, ḣ, …"""
    return to_plain(expr, d.signals.all)


def _expect(condition: bool, what: str) -> None:
    if not condition:
        raise ReportError(f"display form does not reproduce the derivation: {what}")


def _zero(expr) -> bool:
    expr = sp.expand(expr)
    if isinstance(expr, sp.MatrixBase):
        return all(e == 0 for e in expr)
    return expr == 0


def align_lines(entries: Sequence[Entry], relation: str = "=") -> tuple[str, ...]:
    """The body of an ``align*`` (or ``aligned``) for a list of entries."""
    lines: list[str] = []
    for k, entry in enumerate(entries):
        lines.append(f"% entry {entry.key}")
        for r, row in enumerate(entry.rows):
            last = k == len(entries) - 1 and r == len(entry.rows) - 1
            text = f"{row.lhs} &{relation} {row.rhs}" if row.first else rf"&\quad {row.rhs}"
            lines.append(text if last else text + r" \\")
    return tuple(lines)


def _fixed_lines(items: Sequence[tuple[str, str, str]]) -> tuple[str, ...]:
    """``align`` lines for equations whose right sides are LaTeX already (no layout)."""
    return align_lines([Entry(key, (Row(lhs, rhs, True),)) for key, lhs, rhs in items])


def _row_vector(ts: Typesetter, symbols: Iterable[sp.Expr]) -> str:
    """A column vector printed as a transposed row (for long ones)."""
    return ts.bmatrix(sp.Matrix([list(symbols)])) + r"^{\mathsf T}"


def vector(ts: Typesetter, symbols: Iterable[sp.Expr]) -> str:
    return ts.bmatrix(sp.Matrix(list(symbols)))


def _by_signal(d: Derivation):
    """Sort key: constant terms first, then by the signals a term contains, in
    the order q, q̇, q̈, δ, δ̇, δ̈, w_g, ẇ_g (coordinates in their order)."""
    order: list[sp.Symbol] = []
    for group in (d.signals.wing, d.signals.surfaces):
        for attribute in ("value", "rate", "acceleration"):
            order += [getattr(s, attribute) for s in group]
    order += [d.signals.gust.value, d.signals.gust.rate]
    index = {symbol: k for k, symbol in enumerate(order)}

    def key(term: sp.Expr):
        return (sorted(index[s] for s in term.free_symbols if s in index), sp.default_sort_key(term))

    return key


def _by_body(d: Derivation):
    """Sort key: the body whose mass or inertia a term contains, in body order."""
    bodies = d.structure.bodies
    owners = {b.mass: k for k, b in enumerate(bodies)} | {b.inertia: k for k, b in enumerate(bodies)}

    def key(term: sp.Expr):
        return (min((owners[s] for s in term.free_symbols if s in owners), default=-1), sp.default_sort_key(term))

    return key


def _by_acceleration(d: Derivation):
    """Sort key: terms with accelerations first (coordinate order), then rates, then the rest."""
    accelerations = [s.acceleration for s in d.signals.coordinates]
    rates = {s.rate for s in d.signals.all}

    def key(term: sp.Expr):
        symbols = term.free_symbols
        for k, a in enumerate(accelerations):
            if a in symbols:
                return (k, sp.default_sort_key(term))
        if symbols & rates:
            return (len(accelerations), sp.default_sort_key(term))
        return (len(accelerations) + 1, sp.default_sort_key(term))

    return key


# --- sections ----------------------------------------------------------------------------------------------------


def system_context(d: Derivation, ts: Typesetter) -> dict:
    s = d.signals
    coordinates = [(ts.latex(c.value), c.name) for c in s.coordinates]
    return {
        "rotation": ts.bmatrix(rotation(sp.Symbol("phi", real=True)), small=True),
        "coordinates": coordinates,
        "q_vector": vector(ts, [c.value for c in s.coordinates]),
        "bodies": [
            {
                "name": body_latex(d)[b.name],
                "mass": ts.latex(b.mass),
                "inertia": ts.latex(b.inertia),
                "cg": ts.latex(b.cg_xi),
                "frame": b.frame.name,
            }
            for b in d.structure.bodies
        ],
    }


def kinematics_context(d: Derivation, ts: Typesetter) -> dict:
    bodies = []
    for body in d.structure.bodies:
        position = plain(d, body.cg_position())
        velocity = plain(d, body.cg_velocity())
        omega = plain(d, body.angular_velocity())
        _expect(_zero(velocity - plain(d, sp.diff(body.cg_position(), TIME))), f"velocity of {body.name}")
        name = body_latex(d)[body.name]
        items = [
            (f"kinematics:{body.name}:x", rf"x_{{{name}}}", position[0]),
            (f"kinematics:{body.name}:z", rf"z_{{{name}}}", position[1]),
            (f"kinematics:{body.name}:xdot", rf"\dot{{x}}_{{{name}}}", velocity[0]),
            (f"kinematics:{body.name}:zdot", rf"\dot{{z}}_{{{name}}}", velocity[1]),
            (f"kinematics:{body.name}:omega", rf"\omega_{{{name}}}", omega),
        ]
        bodies.append({"name": name, "lines": align_lines(ts.entries(items, TEXT_WIDTH_EM))})
    return {"bodies": bodies}


def energies_context(d: Derivation, ts: Typesetter) -> dict:
    kinetic = sp.expand(plain(d, d.structure.kinetic))
    per_body, total = [], sp.Integer(0)
    for body in d.structure.bodies:
        own = {body.mass, body.inertia}
        part = sp.Add(*[t for t in sp.Add.make_args(kinetic) if t.free_symbols & own])
        total += part
        per_body.append((f"kinetic:{body.name}", rf"T_{{{body_latex(d)[body.name]}}}", part))
    _expect(_zero(total - kinetic), "T as the sum of the bodies' kinetic energies")
    width = TEXT_WIDTH_EM
    kinetic_entries = ts.entries(per_body, width, _by_signal(d))
    gravitational = plain(d, d.structure.gravitational)
    strain = plain(d, d.structure.strain)
    return {
        "kinetic_sum": " + ".join(rf"T_{{{body_latex(d)[b.name]}}}" for b in d.structure.bodies),
        "kinetic": align_lines(kinetic_entries),
        "gravitational": align_lines(ts.entries([("eq3", "U_{g}", gravitational)], width - TAG_EM, _by_body(d))),
        "strain": align_lines(ts.entries([("eq4", "U_{e}", strain)], width - TAG_EM, _by_signal(d))),
        "gravity_vector": ts.bmatrix(d.structure.gravity_vector, small=True),
    }


def _coordinate_force(signal_latex: str) -> str:
    return f"Q_{{{signal_latex}}}"


def lagrange_context(d: Derivation, ts: Typesetter) -> dict:
    s = d.signals
    key = _by_acceleration(d)
    rows = []
    for signal, row in zip(s.coordinates, d.structure.lagrange_rows, strict=True):
        expr = sp.expand(plain(d, row))
        rows.append((f"lagrange:{signal.name}", _coordinate_force(signal.latex), expr))
    lhs_width = max(latex_width(lhs) for _, lhs, _ in rows) + latex_width("=")
    entries = [Entry(k, ts.rows(lhs, expr, TEXT_WIDTH_EM - lhs_width, key)) for k, lhs, expr in rows]

    eq6 = d.structure.eq6_lumped
    gravity = eq6["gravity"]
    g_cos = d.parameters["g"] * sp.cos(d.conditions["theta_t"])
    gravity_vector = sp.expand(gravity / g_cos)
    _expect(not gravity_vector.has(d.parameters["g"], d.conditions["theta_t"]), "Eq 6 gravity ∝ g cos θ_T")
    q = [c.value for c in s.coordinates]
    qdd = [c.acceleration for c in s.coordinates]
    commands = [c.value for c in s.commands]
    small = sp.Matrix(qdd)
    check = eq6["M"] * small + eq6["K"] * sp.Matrix(q) - gravity - eq6["K_c"] * sp.Matrix(commands)
    # The small-angle rows in the lumped parameters are exactly Eq 6.
    small_rows = d.structure.lumped.rewrite(d.structure.small_rows)
    _expect(_zero(check - small_rows), "Eq 6 = small-angle Lagrange rows")

    lumped = [
        (f"eq7:{symbol.name}", ts.latex(symbol), definition)
        for symbol, definition in d.structure.lumped.definitions.items()
    ]
    lumped_entries = ts.entries(lumped, TEXT_WIDTH_EM)
    return {
        "rows": align_lines(entries),
        "mass": ts.bmatrix(eq6["M"]),
        "stiffness": ts.bmatrix(eq6["K"]),
        "gravity": ts.bmatrix(gravity_vector),
        "command": ts.bmatrix(eq6["K_c"]),
        "g_cos": ts.latex(g_cos),
        "q": vector(ts, q),
        "qdd": vector(ts, qdd),
        "commands": vector(ts, commands),
        "force_vector": r"\begin{bmatrix} "
        + r" \\ ".join(_coordinate_force(c.latex) for c in s.coordinates)
        + r" \end{bmatrix}",
        "lumped": align_lines(lumped_entries, r"\equiv"),
        "lumped_count": len(lumped),
    }


def stiff_context(d: Derivation, ts: Typesetter) -> dict:
    s = d.signals
    eps = d.body_parameters["epsilon"]
    scaled = []
    relations = []
    for j, delta in zip(d.system.surface_names, s.surfaces, strict=True):
        row = d.structure.stiff.scaled_rows[delta.value]
        scaled.append((f"stiff:{j}", rf"\varepsilon\, {_coordinate_force(delta.latex)}", row))
        limit = d.structure.stiff.limits[delta.value]
        relations.append((f"eq8:{j}", ts.latex(delta.value), d.structure.stiff.relations[delta.value]))
        _expect(_zero(limit - (delta.value - d.structure.stiff.relations[delta.value])), f"limit of the {j} row")
    eq9 = d.structure.eq9
    g_cos = d.parameters["g"] * sp.cos(d.conditions["theta_t"])
    gravity_vector = sp.expand(eq9["gravity"] / g_cos)
    _expect(not gravity_vector.has(d.parameters["g"], d.conditions["theta_t"]), "Eq 9 gravity ∝ g cos θ_T")
    wing = s.wing
    rows = (
        eq9["M"] * sp.Matrix([c.acceleration for c in wing])
        + eq9["K"] * sp.Matrix([c.value for c in wing])
        - eq9["gravity"]
        - eq9["B_inertial"] * sp.Matrix([c.acceleration for c in s.surfaces])
    )
    _expect(_zero(rows - d.structure.stiff.rows), "Eq 9 = the retained rows")
    return {
        "epsilon": ts.latex(eps),
        "stiffness_names": ", ".join(ts.latex(d.body_parameters[f"K_delta_{j}"]) for j in d.system.surface_names),
        "scaled": align_lines(ts.entries(scaled, TEXT_WIDTH_EM)),
        "relations": align_lines(ts.entries(relations, TEXT_WIDTH_EM / 2)),
        "mass": ts.bmatrix(eq9["M"]),
        "stiffness": ts.bmatrix(eq9["K"]),
        "gravity": ts.bmatrix(gravity_vector),
        "inertial": ts.bmatrix(eq9["B_inertial"]),
        "g_cos": ts.latex(g_cos),
        "q": vector(ts, [c.value for c in wing]),
        "qdd": vector(ts, [c.acceleration for c in wing]),
        "surface_acc": vector(ts, [c.acceleration for c in s.surfaces]),
        "force_vector": r"\begin{bmatrix} "
        + r" \\ ".join(_coordinate_force(c.latex) for c in wing)
        + r" \end{bmatrix}",
    }


def damping_context(d: Derivation, ts: Typesetter) -> dict:
    s = d.signals
    rates = sp.Matrix([c.rate for c in s.wing])
    damping = -d.structure.damping_forces.jacobian(rates)
    mass = d.structure.eq9["M"]
    modal = d.structure.damping_rates  # diag(2ζω) of Eq 11, as the derivation stated it
    _expect(modal.is_diagonal(), "the damping is M times a diagonal matrix")
    _expect(_zero(sp.expand(mass * modal - damping)), "the damping matrix is M diag(2ζω)")
    _expect(_zero(-mass * modal * rates - d.structure.damping_forces), "Eq 11")
    virtual = [sp.Symbol("virtual_h", real=True), sp.Symbol("virtual_theta", real=True)]
    work_entries = ts.entries([("damping:work", r"\delta W_{\mathrm{nc}}", d.structure.damping_work)], TEXT_WIDTH_EM)
    return {
        "work": align_lines(work_entries),
        "mass": ts.bmatrix(mass),
        "modal": ts.bmatrix(modal),
        "rates": ts.bmatrix(rates),
        "virtual": [ts.latex(v) for v in virtual],
    }


def pressure_context(d: Derivation, ts: Typesetter) -> dict:
    pw = d.aerodynamics.pressure
    surfaces = list(d.system.surface_names)
    integrals = [a for a in sp.preorder_traversal(pw.virtual_work) if isinstance(a, sp.Integral)]
    _expect(bool(integrals), "δW of the pressure is an integral")
    limits = integrals[0].limits
    x = limits[0][0]
    # The indicator of each surface, χ_j(x) = 1 on the surface: a named function of the derivation.
    chi_rows = []
    for chi, piece in pw.indicators.items():
        hinge = [j for j in surfaces if piece.has(sp.Symbol(f"x_f_{j}", real=True))]
        _expect(len(hinge) == 1 and chi.func.__name__ == f"chi_{hinge[0]}", "one indicator per surface")
        chi_rows.append((surfaces.index(hinge[0]), chi, piece))
    chi_rows.sort(key=lambda r: r[0])
    displacement = pw.displacement
    virtual_order = [str(v) for v in ("virtual_h", "virtual_theta", *[f"virtual_delta_{j}" for j in surfaces])]

    def by_virtual(term: sp.Expr):
        names = {str(s) for s in term.free_symbols}
        return next((k for k, n in enumerate(virtual_order) if n in names), len(virtual_order))

    pressure = integrals[0].function.atoms(sp.core.function.AppliedUndef)
    pressure = sorted((f for f in pressure if f.func.__name__ == "p"), key=sp.default_sort_key)
    _expect(len(pressure) == 1, "one pressure distribution p(x, y, t)")
    p = pressure[0]
    virtual_z = sp.Symbol("virtual_z", real=True)
    work = -sp.Integral(p * virtual_z, *limits)
    _expect(integrals[0] == sp.Integral(sp.expand(p * pw.displacement), *limits), "δW = −∫∫ p δz dx dy")
    _expect(pw.virtual_work == -integrals[0], "δW = −∫∫ p δz dx dy")
    names = ["h", "theta", *[f"delta_{j}" for j in surfaces]]
    signals = {c.name: c for c in d.signals.coordinates}
    resultant_names = {"h": ("L", -1), "theta": ("M_p", 1)} | {f"delta_{j}": (f"H_{j}", 1) for j in surfaces}
    forces = []
    for name, force in zip(names, pw.forces, strict=False):
        resultant, sign = resultant_names[name]
        _expect(_zero(sign * pw.resultants[resultant] - force), f"Q_{name} named {resultant}")
        shown = _shown_force(force)
        named = sign * sp.Symbol(resultant, real=True)
        forces.append(
            {
                "lhs": _coordinate_force(signals[name].latex),
                "integral": ts.latex(shown),
                "named": ts.latex(named),
            }
        )
    return {
        "work": ts.latex(work),
        "displacement": align_lines(
            ts.entries([("eq13", r"\delta z", displacement)], TEXT_WIDTH_EM - TAG_EM, order=by_virtual)
        ),
        "indicators": [_indicator(ts, chi, piece, x) for _, chi, piece in chi_rows],
        "forces": forces,
        "x": ts.latex(x),
    }


def _shown_force(force: sp.Expr) -> sp.Expr:
    """A generalized force −∫∫ f dx dy with its integrand factored (χ_j(x) stays a factor)."""
    integral = next(a for a in sp.preorder_traversal(force) if isinstance(a, sp.Integral))
    integrand = sp.factor(integral.function)
    _expect(_zero(sp.expand(integrand - integral.function)), "integrand")
    return force.xreplace({integral: sp.Integral(integrand, *integral.limits)})


def _indicator(ts: Typesetter, chi: sp.Expr, piece: sp.Piecewise, x: sp.Symbol) -> dict:
    """χ_j(x) = 1 for a ≤ x ≤ b, 0 otherwise: the bounds read from the Piecewise."""
    (one, condition), (zero, otherwise) = piece.args
    _expect(one == 1 and zero == 0 and otherwise == sp.true, "indicator is 1 on the surface, 0 elsewhere")
    lower = [r.rhs for r in condition.args if isinstance(r, sp.GreaterThan) and r.lhs == x]
    upper = [r.rhs for r in condition.args if isinstance(r, sp.LessThan) and r.lhs == x]
    _expect(len(lower) == 1 and len(upper) == 1 and len(condition.args) == 2, "indicator bounds")
    return {
        "lhs": ts.latex(chi),
        "lower": ts.latex(lower[0]),
        "upper": ts.latex(upper[0]),
        "x": ts.latex(x),
    }


def coefficients_context(d: Derivation, ts: Typesetter) -> dict:
    alpha = sp.Symbol("alpha", real=True)
    alpha_dot = sp.Symbol("alpha_dot", real=True)
    alpha_rate = sp.diff(d.aerodynamics.angle_of_attack, TIME)
    replace = {d.aerodynamics.angle_of_attack: alpha, alpha_rate: alpha_dot}
    resultants = []
    for key, lhs, expr in (("eq15", "L", d.aerodynamics.lift), ("eq16", "M_{p}", d.aerodynamics.moment)):
        shown = expr.xreplace(replace)
        back = shown.xreplace({alpha: d.aerodynamics.angle_of_attack, alpha_dot: alpha_rate})
        _expect(_zero(back - expr), f"{key} with α")
        _expect(not shown.has(d.conditions["theta_t"]), f"{key} in α")
        resultants.append((key, lhs, plain(d, shown)))
    aero = d.aerodynamics.aero_forces
    q_rows = [(f"aero:{c.name}", _coordinate_force(c.latex), aero[k]) for k, c in enumerate(d.signals.wing)]
    eq17_entries = []
    for name in ("Q_0", "Q_thetaT", "K_a", "D_a", "M_a", "B_0", "B_1", "E"):
        entries, _ = ts.matrix_entries(f"eq17:{name}", MATRIX_LATEX[name], d.aerodynamics.eq17[name], TEXT_WIDTH_EM)
        eq17_entries.extend(entries)
    return {
        "alpha_rate": ts.latex(plain(d, alpha_rate)),
        "alpha": align_lines(
            ts.entries([("eq1", r"\alpha", plain(d, d.aerodynamics.angle_of_attack))], TEXT_WIDTH_EM - TAG_EM)
        ),
        "resultants": {
            key: align_lines(ts.entries([(key, lhs, e)], TEXT_WIDTH_EM - TAG_EM)) for key, lhs, e in resultants
        },
        "aero_rows": align_lines(ts.entries(q_rows, TEXT_WIDTH_EM, _by_signal(d))),
        "eq17_lines": align_lines(eq17_entries),
        "gust": vector(ts, [d.signals.gust.value, d.signals.gust.rate]),
    }


MATRIX_LATEX = {
    "M_s": "M_{s}",
    "M_a": "M_{a}",
    "D_s": "D_{s}",
    "D_a": "D_{a}",
    "K_s": "K_{s}",
    "K_a": "K_{a}",
    "Q_0": "Q_{0}",
    "Q_thetaT": r"Q_{\theta_{T}}",
    "M_g": "M_{g}",
    "B_2": "B_{2}",
    "B_1": "B_{1}",
    "B_0": "B_{0}",
    "E": "E",
}


def eq18_context(d: Derivation, ts: Typesetter) -> dict:
    matrices = []
    for name, matrix in d.eq18.matrices.items():
        entries, zeros = ts.matrix_entries(f"eq18:{name}", MATRIX_LATEX[name], matrix, TEXT_WIDTH_EM)
        matrices.append(
            {
                "name": name,
                "latex": MATRIX_LATEX[name],
                "shape": f"{matrix.rows}\\times{matrix.cols}",
                "lines": align_lines(entries),
                "zeros": zeros,
                "all_zero": not entries,
            }
        )
    s = d.signals
    return {
        "matrices": matrices,
        "q": vector(ts, [c.value for c in s.wing]),
        "delta": vector(ts, [c.value for c in s.surfaces]),
        "w": vector(ts, [s.gust.value, s.gust.rate]),
        "names": MATRIX_LATEX,
    }


def perturbation_context(d: Derivation, ts: Typesetter) -> dict:
    pert = d.eq22
    equilibrium = pert.equilibrium
    unknowns = list(pert.equilibrium_unknowns)
    solution = d.aerodynamics.equilibrium_solution
    # Each row of Eq 19 rearranged for its own unknown (the last in terms of
    # the others: K_s − K_a is triangular), checked against the stage's solution.
    solved = []
    for k, u in enumerate(unknowns):
        coefficient = sp.diff(equilibrium[k], u)
        _expect(coefficient != 0 and not coefficient.has(u), f"row {k + 1} of Eq 19 is linear in {u}")
        value = -equilibrium[k].xreplace({u: 0}) / coefficient
        full = value.xreplace(solution)
        _expect(_zero(sp.simplify(full - solution[u])), f"{u} of Eq 19")
        numerator, denominator = sp.fraction(sp.together(value))
        negative = [t.could_extract_minus_sign() for t in sp.Add.make_args(sp.expand(numerator))]
        if 2 * sum(negative) > len(negative):  # show the numerator mostly positive
            numerator, denominator = -numerator, -denominator
        solved.append((f"eq19:{u.name}", ts.latex(u), sp.expand(numerator) / sp.expand(denominator)))
    rows = [(f"eq19:row{k + 1}", "0", row) for k, row in enumerate(equilibrium)]
    wing = d.aerodynamics.wing_descriptor
    k = len(wing.implicit_rows)
    states = [sp.Symbol(n, real=True) for n in wing.states]
    inputs = [sp.Symbol(n, real=True) for n in wing.inputs]
    form = d.eq18
    n = form.mass.rows
    eye, zero = sp.eye(n), sp.zeros(n, n)
    _expect(_zero(wing.E - sp.diag(form.mass, eye)), "E = diag(M_s - M_a, I)")
    _expect(_zero(wing.F - sp.BlockMatrix([[-form.damping, -form.stiffness], [eye, zero]]).as_explicit()), "F")
    inputs_g = sp.Matrix.hstack(form["B_2"], form["B_1"], form["B_0"], form["E"])
    _expect(_zero(wing.G - sp.Matrix.vstack(inputs_g, sp.zeros(n, inputs_g.cols))), "G")
    blocks = {}
    for name, matrix in (("E", wing.E), ("F", wing.F), ("G", wing.G)):
        entries, zeros = ts.matrix_entries(f"eq22:{name}", rf"\mathcal{{{name}}}", matrix, TEXT_WIDTH_EM)
        blocks[name] = {
            "lines": align_lines(entries),
            "zeros": len(zeros),
            "shape": f"{matrix.rows}\\times{matrix.cols}",
        }
    return {
        "equilibrium_rows": align_lines(ts.entries(rows, TEXT_WIDTH_EM)),
        "solution": align_lines(ts.entries(solved, TEXT_WIDTH_EM)),
        "q0": vector(ts, unknowns),
        "delta0": vector(ts, pert.surface_bias),
        "x": _row_vector(ts, states),
        "u": _row_vector(ts, inputs),
        "blocks": blocks,
        "mass_rows": k,
    }


def components_context(d: Derivation, ts: Typesetter) -> dict:
    s_lap = d.laplace
    names = latex_names(d)
    actuators, act_items = [], []
    for j, delta, command in zip(d.system.surface_names, d.signals.surfaces, d.signals.commands, strict=True):
        lhs = rf"\frac{{{ts.latex(delta.value)}(s)}}{{{ts.latex(command.value)}(s)}}"
        actuators.append((f"eq23:{j}", lhs, ts.transfer_function(d.actuators.transfer_functions[j], s_lap)))
        r = d.actuators.realizations[j]
        _expect(r.states == (delta.value, delta.rate), f"{j} actuator states are δ and its rate")
        for state, derivative in zip(r.states, r.derivatives, strict=True):
            # d/dt of each state: "δ̇ = δ̇" read as a tautology where the rate state is written as δ̇ (review)
            act_items.append((f"act:{j}:{state.name}", rf"\frac{{d}}{{dt}}{ts.latex(state)}", derivative))
    turbulence = d.turbulence.realization
    turb_items = [
        (f"turb:{state.name}", _accent("dot", names[state.name]), derivative)
        for state, derivative in zip(turbulence.states, turbulence.derivatives, strict=True)
    ]
    turb_items.append(("turb:w_g", ts.latex(d.signals.gust.value), turbulence.output))
    if turbulence.output_rate is not None:
        turb_items.append(("turb:w_g_dot", ts.latex(d.signals.gust.rate), turbulence.output_rate))
    sensors = []
    for name, expr in d.sensors.accelerations.items():
        shown = -sp.factor_terms(-expr)  # −(ḧ + d θ̈)/g, as the paper writes Eq 25
        _expect(_zero(shown - expr), f"Eq 25 {name}")
        sensors.append((f"eq25:{name}", rf"\ddot{{z}}_{{\mathrm{{{name.upper()}}}}}", shown))
    full = d.full
    return {
        "actuators": _fixed_lines(actuators),
        "actuator_states": align_lines(ts.entries(act_items, TEXT_WIDTH_EM)),
        "turbulence_tf": ts.latex(d.turbulence.transfer_function),
        "turbulence_states": align_lines(ts.entries(turb_items, TEXT_WIDTH_EM)),
        "sensors": align_lines(ts.entries(sensors, TEXT_WIDTH_EM - TAG_EM)),
        "laplace": ts.latex(s_lap),
        "states": [ts.latex(sp.Symbol(n, real=True)) for n in full.states],
        "state_names": list(full.states),
        "inputs": [ts.latex(sp.Symbol(n, real=True)) for n in full.inputs],
        "outputs": list(full.outputs),
        "n_states": len(full.states),
        "gust_rate_feedthrough": turbulence.output_rate is not None
        and turbulence.output_rate.has(sp.Symbol("eta", real=True)),
    }
