"""The report's key equations, read back from the committed LaTeX with
SymPy's LaTeX parser and compared with references written by hand here
(Eqs 1, 7, 9, 11, 17, 18, 19, 22, 25).

The LaTeX wraps every symbol as ``\\sym{<LaTeX name>}``; the reader replaces
each by a placeholder ``a_{k}``, parses, and maps the placeholders back to
symbols through the declared LaTeX names. A reference is a hand-written
SymPy expression in the same symbol names; the difference must simplify
to zero, and every nonzero entry (and no other) must be printed.
"""

import re

import pytest
import sympy as sp
from sympy.parsing.latex import parse_latex

from bact_symbolic.derivation import bact
from bact_symbolic.report import build, content

TEX = build.default_output_dir() / build.TEX_NAME
SURFACES = ("te", "us", "ls")


def S(name: str) -> sp.Symbol:
    return sp.Symbol(name, real=True)


# --- reading the LaTeX back --------------------------------------------------------------------------------------


def _balanced(text: str, start: int) -> int:
    """Index after the brace group opening at ``start``."""
    depth = 0
    for k in range(start, len(text)):
        depth += {"{": 1, "}": -1}.get(text[k], 0)
        if depth == 0:
            return k + 1
    raise ValueError("unbalanced braces")


class Reader:
    def __init__(self, tex: str, latex_to_name: dict[str, set[str]]) -> None:
        self.tex = tex
        self.latex_to_name = latex_to_name

    def parse(self, latex: str) -> sp.Expr:
        """Parse one printed expression (symbols as ``\\sym{...}``)."""
        placeholders: dict[str, sp.Symbol] = {}
        out, k = [], 0
        while True:
            start = latex.find(r"\sym{", k)
            if start < 0:
                out.append(latex[k:])
                break
            end = _balanced(latex, start + 4)
            (name,) = self.latex_to_name[latex[start + 5 : end - 1]]  # unambiguous
            placeholder = f"a_{{{len(placeholders)}}}"
            placeholders[placeholder] = S(name)
            out += [latex[k:start], f" {placeholder} "]
            k = end
        text = "".join(out)
        text = text.replace(r"\bigl(", "(").replace(r"\bigr)", ")").replace("{}", " ")
        # A product with a parenthesis must not read as a function call.
        text = re.sub(r"(\}|\))\s*(\\left\(|\()", r"\1 \\cdot \2", text)
        parsed = parse_latex(text)
        return parsed.xreplace({sp.Symbol(p): s for p, s in placeholders.items()})

    def entries(self) -> dict[str, str]:
        """``% entry <key>`` → the right side printed after it (all its rows)."""
        found: dict[str, str] = {}
        key, rows = None, []
        for line in self.tex.splitlines():
            is_end = line.startswith(r"\end{align") or line.startswith(r"\end{aligned")
            if line.startswith("% entry ") or is_end:
                if key is not None:
                    found[key] = " ".join(rows)
                key, rows = (line.removeprefix("% entry ").strip(), []) if not is_end else (None, [])
                continue
            if key is not None:
                text = line.strip().removesuffix(r"\\").strip()
                if text.startswith(r"&\quad"):
                    rows.append(text.removeprefix(r"&\quad"))
                else:
                    match = re.match(r"^.*?&(=|\\equiv) (.*)$", text)
                    assert match, f"entry {key}: no relation in {text!r}"
                    rows.append(match.group(2))
        return found

    def matrix(self, key: str) -> sp.Matrix:
        """The ``bmatrix`` printed after ``% matrix <key>``."""
        marker = self.tex.index(f"% matrix {key}\n")
        start = self.tex.index(r"\begin{bmatrix}", marker) + len(r"\begin{bmatrix}")
        end = self.tex.index(r"\end{bmatrix}", start)
        rows = [row.split("&") for row in self.tex[start:end].split(r"\\")]
        return sp.Matrix([[self.parse(cell) for cell in row] for row in rows])


@pytest.fixture(scope="module")
def reader() -> Reader:
    d = bact.derive()
    names = content.latex_names(d)
    inverse: dict[str, set[str]] = {}
    for name, latex in names.items():
        inverse.setdefault(latex, set()).add(name)
    return Reader(TEX.read_text(encoding="utf-8"), inverse)


@pytest.fixture(scope="module")
def entries(reader) -> dict[str, str]:
    return reader.entries()


def assert_same(parsed: sp.Expr, expected: sp.Expr, what: str) -> None:
    assert sp.simplify(parsed - expected) == 0, f"{what}: report {parsed} != reference {expected}"


def check_matrix(reader: Reader, entries: dict[str, str], prefix: str, expected: sp.Matrix) -> None:
    """Every nonzero entry printed as ``prefix[i,j]`` and equal to the reference; no other printed."""
    printed = {k for k in entries if k.startswith(prefix + "[")}
    wanted = set()
    for i in range(expected.rows):
        for j in range(expected.cols):
            key = f"{prefix}[{i + 1},{j + 1}]"
            if sp.simplify(expected[i, j]) == 0:
                continue
            wanted.add(key)
            assert key in entries, f"{key} missing from the report"
            assert_same(reader.parse(entries[key]), expected[i, j], key)
    assert printed == wanted, f"{prefix}: printed {sorted(printed - wanted)} should be zero"


# --- hand-written references -------------------------------------------------------------------------------------

q, U, c, area, l_ref = S("q_psf"), S("velocity_fps"), S("c"), S("S"), S("l_ref")
m, I_theta, s_ht = S("m"), S("I_theta"), S("s_htheta")
CLa, CMa, CLad, CMad, CLq, CMq = (S(n) for n in ("C_Lalpha", "C_Malpha", "C_Lalphadot", "C_Malphadot", "C_Lq", "C_Mq"))
M_s = sp.Matrix([[m, s_ht], [s_ht, I_theta]])
MODAL = sp.diag(2 * S("zeta_h") * S("omega_h"), 2 * S("zeta_theta") * S("omega_theta"))
K_s = sp.diag(S("K_h"), S("K_theta"))
B_2 = -sp.Matrix([[S(f"s_hdelta_{j}") for j in SURFACES], [S(f"s_thetadelta_{j}") for j in SURFACES]])


def aerodynamic_matrices() -> dict[str, sp.Matrix]:
    """Eq 17 by hand: Q_h = −L, Q_θ = M_p with α = θ_T + θ + ḣ/U + lθ̇/U − w_g/U and
    α̇ = θ̇ + ḧ/U + lθ̈/U − ẇ_g/U in L = q̄S[...], M_p = q̄Sc[...]."""
    qS, k = q * area, c / (2 * U)
    lift = {j: (S(f"C_Ldelta_{j}"), S(f"C_Ldeltadot_{j}")) for j in SURFACES}
    moment = {j: (S(f"C_Mdelta_{j}"), S(f"C_Mdeltadot_{j}")) for j in SURFACES}
    return {
        "M_a": sp.Matrix(
            [[-qS * k * CLad / U, -qS * k * CLad * l_ref / U], [qS * c * k * CMad / U, qS * c * k * CMad * l_ref / U]]
        ),
        "D_a": sp.Matrix(
            [
                [-qS * CLa / U, -qS * (CLa * l_ref / U + k * (CLad + CLq))],
                [qS * c * CMa / U, qS * c * (CMa * l_ref / U + k * (CMad + CMq))],
            ]
        ),
        "K_a": sp.Matrix([[0, -qS * CLa], [0, qS * c * CMa]]),
        "Q_0": sp.Matrix([-qS * S("C_L0"), qS * c * S("C_M0")]),
        "Q_thetaT": sp.Matrix([-qS * CLa, qS * c * CMa]),
        "B_1": sp.Matrix([[-qS * k * lift[j][1] for j in SURFACES], [qS * c * k * moment[j][1] for j in SURFACES]]),
        "B_0": sp.Matrix([[-qS * lift[j][0] for j in SURFACES], [qS * c * moment[j][0] for j in SURFACES]]),
        "E": sp.Matrix([[qS * CLa / U, qS * k * CLad / U], [-qS * c * CMa / U, -qS * c * k * CMad / U]]),
    }


# --- tests -------------------------------------------------------------------------------------------------------


def test_eq7_lumped_parameters(reader, entries):
    """Eq 7 from T = ½m₁(ḣ+e₁θ̇)² + ½I₁θ̇² + Σ ½m_j(ḣ+e_jθ̇+r_j(θ̇+δ̇_j))² + ½I_j(θ̇+δ̇_j)²."""
    m1, I1, e1 = S("m_1"), S("I_1"), S("e_1")
    mj = {j: S(f"m_{j}") for j in SURFACES}
    Ij = {j: S(f"I_{j}") for j in SURFACES}
    ej = {j: S(f"e_{j}") for j in SURFACES}
    rj = {j: S(f"r_{j}") for j in SURFACES}
    expected = {
        "m": m1 + sum(mj.values()),
        "s_htheta": m1 * e1 + sum(mj[j] * (ej[j] + rj[j]) for j in SURFACES),
        "I_theta": I1 + m1 * e1**2 + sum(Ij[j] + mj[j] * (ej[j] + rj[j]) ** 2 for j in SURFACES),
    }
    for j in SURFACES:
        expected[f"s_hdelta_{j}"] = mj[j] * rj[j]
        expected[f"s_thetadelta_{j}"] = Ij[j] + mj[j] * rj[j] * (rj[j] + ej[j])
        expected[f"I_delta_{j}"] = Ij[j] + mj[j] * rj[j] ** 2
    printed = {k.removeprefix("eq7:") for k in entries if k.startswith("eq7:")}
    assert printed == set(expected)
    for name, value in expected.items():
        assert_same(reader.parse(entries[f"eq7:{name}"]), value, f"Eq 7 {name}")


def test_eq9_wing_equations(reader):
    """Eq 9: M q̈ + K q = [m; s_hθ] g cos θ_T − [s_hδ; s_θδ] δ̈ + Q (stiff actuators)."""
    assert reader.matrix("eq9:M") == M_s
    assert reader.matrix("eq9:K") == K_s
    assert reader.matrix("eq9:gravity") == sp.Matrix([m, s_ht])
    assert reader.matrix("eq9:B_inertial") == B_2


def test_eq11_damping(reader):
    """Eq 11: Q_nc = −M diag(2ζ_hω_h, 2ζ_θω_θ) q̇."""
    assert reader.matrix("eq11:M") == M_s
    parsed = reader.matrix("eq11:modal")
    assert sp.simplify(parsed - MODAL) == sp.zeros(2, 2)


def test_eq17_aerodynamic_matrices(reader, entries):
    for name, matrix in aerodynamic_matrices().items():
        check_matrix(reader, entries, f"eq17:{name}", matrix)


def test_eq18_matrices(reader, entries):
    expected = aerodynamic_matrices() | {
        "M_s": M_s,
        "D_s": M_s * MODAL,
        "K_s": K_s,
        "M_g": sp.Matrix([m, s_ht]),
        "B_2": B_2,
    }
    for name, matrix in expected.items():
        check_matrix(reader, entries, f"eq18:{name}", matrix)
    assert {k.split("[")[0] for k in entries if k.startswith("eq18:")} == {f"eq18:{n}" for n in expected}


def test_eq22_descriptor_form(reader, entries):
    """Eq 22 as E ẋ = F x + G u: E = diag(M_s − M_a, I), F = [[−(D_s − D_a), −(K_s − K_a)], [I, 0]],
    G = [[B_2, B_1, B_0, E], [0]] with x = (ḣ, θ̇, h, θ), u = (δ̈, δ̇, δ, w_g, ẇ_g)."""
    a = aerodynamic_matrices()
    D_s = M_s * MODAL
    E = sp.diag(M_s - a["M_a"], sp.eye(2))
    F = sp.Matrix(sp.BlockMatrix([[-(D_s - a["D_a"]), -(K_s - a["K_a"])], [sp.eye(2), sp.zeros(2, 2)]]))
    G = sp.Matrix.vstack(sp.Matrix.hstack(B_2, a["B_1"], a["B_0"], a["E"]), sp.zeros(2, 11))
    for name, matrix in (("E", E), ("F", F), ("G", G)):
        check_matrix(reader, entries, f"eq22:{name}", matrix)


def test_eq1_eq19_eq25(reader, entries):
    theta_t = S("theta_t")
    alpha = theta_t + S("theta") + S("h_dot") / U + l_ref * S("theta_dot") / U - S("w_g") / U
    assert_same(reader.parse(entries["eq1"]), alpha, "Eq 1")
    # Eq 19, second row: (K_θ − q̄ S c C_Mα) θ_0 = q̄ S c (C_M0 + C_Mα θ_T + Σ C_Mδ δ_0) + g s_hθ cos θ_T
    load = q * area * c * (S("C_M0") + CMa * theta_t + sum(S(f"C_Mdelta_{j}") * S(f"delta_{j}_0") for j in SURFACES))
    theta_0 = (load + S("g") * s_ht * sp.cos(theta_t)) / (S("K_theta") - q * area * c * CMa)
    assert_same(reader.parse(entries["eq19:theta_0"]), theta_0, "Eq 19 θ_0")
    for sensor in ("lei", "leo", "tei", "teo"):
        expected = -(S("h_ddot") + S(f"d_{sensor}") * S("theta_ddot")) / S("g")
        assert_same(reader.parse(entries[f"eq25:{sensor}"]), expected, f"Eq 25 {sensor}")


def test_reader_rejects_a_wrong_reference(reader, entries):
    """The comparison can fail: a sign error in a reference is caught."""
    wrong = aerodynamic_matrices()["K_a"].copy()
    wrong[1, 1] = -wrong[1, 1]
    with pytest.raises(AssertionError):
        check_matrix(reader, entries, "eq17:K_a", wrong)
