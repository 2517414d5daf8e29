"""Closed-loop flutter: the lowest q̄ at which plant and controller together
are unstable, the boundary over speed, the closed-loop eigenvalues, and the
data of closed-loop V-g and root-locus diagrams.

Stability is that of every closed-loop eigenvalue: Re s < 0, or |z| < 1 for
a digital controller, whose eigenvalues are also given as s = ln(z)/dt (the
growth rate Re s = ln|z|/dt in 1/s and the frequency |Im s|/2π in Hz of the
sampled motion; |Im s| ≤ π/dt). Only the states the controller's commands
reach take part in the loop (``analysis.reach.reached_mask``): the others (the
turbulence filter, the actuators of undriven surfaces) drive the loop but
are not driven by it, so their eigenvalues are the plant's own; they are
included as they are.

``LoopGrowth`` builds the loop part's matrices, batched over q̄, from the
model's coefficients where the loop's form allows: for a continuous loop
without feed-through as an affine term plus the mass block's low-rank solve
(``affine_loop``); with a feed-through, or digital, from the loop part's
plant matrices built the same way (``_coefficient_plant``), the algebraic
loop solved and, when digital, discretized (else from ``Model.matrices``). The
flutter point comes from the open loop's kernel on the loop's matrices
(``loop_search``: Hurwitz scan of the grid, hump rule, verified polynomial
zero, roots followed from q̄ = 0), and from the search on every sample
(largest growth rate, ``first_crossing``: scan, hump refinement, Brent)
where that kernel does not settle it. What a search at one speed needs
before its first q̄ (the loop, its evaluator, the q̄ = 0 eigenvalues and
their names) is kept per model, controller and speed, as the open-loop
analysis keeps its in-vacuo modes.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from bact_symbolic.analysis.flutter import (
    TRACKING_STEPS,
    FlutterBoundary,
    FlutterPoint,
    RootLocusData,
    VgData,
    _check_q_grid,
    check_search,
    first_crossing,
    mass_singularity,
    mode_names,
    structural_mass_singular,
    sweep,
    track_modes,
    tracked_vg_data,
)
from bact_symbolic.analysis.flutter_search import MARGINAL_GROWTH, determinant
from bact_symbolic.analysis.modes import assignment, participation_base
from bact_symbolic.analysis.reach import reached_mask
from bact_symbolic.analysis.stability import on_boundary, split_members, split_spread
from bact_symbolic.controller import loop_search
from bact_symbolic.controller.file import Controller, check_controller, check_signals
from bact_symbolic.controller.loop import (
    IllPosedLoop,
    close_arrays,
    controller_state_names,
    delayed,
    digital_scale,
    poles_at_zero,
    s_plane,
    surface_states,
    zoh,
)
from bact_symbolic.model import Model, check_scalar


@dataclass(frozen=True)
class ClosedLoopFlutterPoint(FlutterPoint):
    """The first closed-loop instability at one speed (the fields of
    ``FlutterPoint``): ``eigenvalue`` is the unstable closed-loop pole as s
    (1/s, rad/s; ln(z)/dt when digital, ``z`` the pole itself), ``mode`` the
    open-loop pole it continues (a wing mode as the open-loop analysis names
    it, "<surface> actuator", "controller" or "plant"; the loop closed at
    q̄ = 0, then q̄ raised). q̄ = 0 when the loop is unstable already wind-off."""

    controller: str = ""
    sample_period_s: float = 0.0
    z: complex | None = None

    def as_dict(self) -> dict:
        data = super().as_dict() | {"controller": self.controller, "closed_loop": True}
        data["sample_period_s"] = self.sample_period_s if self.sample_period_s > 0 else None
        data["z"] = None if self.z is None else [self.z.real, self.z.imag]
        return data


@dataclass(frozen=True)
class ClosedLoopEigenvalues:
    """Every closed-loop eigenvalue at one condition: ``s`` (1/s, rad/s;
    ln(z)/dt for a digital loop, whose poles are ``z``), by frequency."""

    q_psf: float
    velocity_fps: float
    s: np.ndarray
    z: np.ndarray | None
    sample_period_s: float
    modes: tuple[str, ...] | None = None  # (where asked for: each eigenvalue's name, as ``s``)
    at_zero: np.ndarray | None = None  # (a digital loop's: which poles are z = 0, ``loop.poles_at_zero``)

    @property
    def stable(self) -> bool:
        return bool(np.all((self.s.real < MARGINAL_GROWTH) | self.on_boundary))

    @functools.cached_property
    def on_boundary(self) -> np.ndarray:
        """Which poles lie on the stability boundary, as the analyses count it (``stability.on_boundary``)."""
        return on_boundary(self.s, MARGINAL_GROWTH, digital_scale(self.sample_period_s))


@dataclass(frozen=True)
class AffineLoop:
    """A continuous loop's matrix M(q̄) (psf, (k,) → (k, N, N)), and the factor
    δ(q̄) ((k,) → (k,), named as the kernels' protocol names it) that makes
    δ(q̄)·det(sI − M(q̄)) a polynomial in q̄ of degree ``degree``:
    det(M₀ + q̄M₁), times det(I − D_c D(q̄)) with a controller feed-through."""

    matrix: Callable[[np.ndarray], np.ndarray]
    degree: int
    mass_determinant: Callable[[np.ndarray], np.ndarray]


class LoopGrowth:
    """Closed-loop eigenvalues and growth rate at one speed, batched over q̄.

    Calling it with q̄ (psf, any shape) gives the largest growth rate (1/s)
    of the closed loop, ``eigenvalues(q)`` the eigenvalues of its loop part
    (s-plane) and ``loop_matrix(q)`` that part's state matrix."""

    def __init__(self, model: Model, controller: Controller, velocity_fps: float) -> None:
        check_signals(controller, model)
        self.model = model
        self.controller = controller
        self.velocity = check_scalar("velocity_fps", velocity_fps)
        self.u_cols = [model.input_names.index(name) for name in controller.outputs]
        self.y_rows = [model.output_names.index(name) for name in controller.inputs]
        self.K = delayed(controller)
        self.loop = None  # the loop part of the plant's states, found on the first evaluation
        self._at_zero = None  # the plant at q̄ = 0
        self._outside = (None, None)  # the last outside block and its largest real part

    def loop_part(self) -> np.ndarray:
        """Which plant states are in the loop (boolean, ``model.state_names`` order)."""
        if self.loop is None:
            self.plant(np.float64(0.0))
        return self.loop

    @property
    def states(self) -> tuple[str, ...]:
        """Plant-state names of the loop part, then the controller's."""
        inside = (name for name, flag in zip(self.model.state_names, self.loop_part(), strict=True) if flag)
        return (*inside, *controller_state_names(self.controller))

    def plant(self, q: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The plant's (A, B, C, D) at q̄ (batched) and which states are outside the loop
        (at q̄ = 0, asked for several times while a search is prepared, evaluated once)."""
        at_zero = np.ndim(q) == 0 and q == 0
        if at_zero and self._at_zero is not None:
            return self._at_zero
        found = self._plant(q)
        if at_zero:
            self._at_zero = found
        return found

    def _plant(self, q):
        m = self.model.matrices(q, self.velocity)
        A, B, C, D = m.A, m.B, m.C, m.D
        if self.loop is None:
            # the states the commands reach at any q̄, not only at this one: a surface without
            # inertial coupling reaches the wing only through the airloads (their entries at 1 psf)
            airloads = self.model.matrices(np.float64(1.0), self.velocity)
            self.loop = reached_mask(A, B, self.u_cols) | reached_mask(airloads.A, airloads.B, self.u_cols)
            self._index()
        if self._outside_index.size:
            driven = np.any(A[..., self._outside_index[:, None], self._inside]) or np.any(
                B[..., self._outside_index[:, None], self._u]
            )
            if driven:  # never for the BACT model: checked, not assumed
                self.loop = reached_mask(A, B, self.u_cols) | self.loop
                self._index()
        return A, B, C, D, ~self.loop

    def _index(self) -> None:
        """Index arrays of the loop part and the controller's products that do not change with q̄."""
        self._inside = np.nonzero(self.loop)[0]
        self._outside_index = np.nonzero(~self.loop)[0]
        self._u = np.asarray(self.u_cols)
        self._y = np.asarray(self.y_rows)
        K = self.K
        #: without a feed-through the algebraic loop is empty: A_cl = [[A, B C_c], [B_c C, A_c + B_c D C_c]]
        self._static_free = not np.any(K.D)

    def affine_loop(self) -> AffineLoop | None:
        """The loop part's closed-loop matrix as a function of q̄ (psf, (k,)) built
        from the model's coefficients: X₀ + q̄ X₁ + W T(q̄) P, where T(q̄) =
        (M₀ + q̄ M₁)⁻¹ (R₀ + q̄ R₁) are the rows of the implicit states (the
        mass block's solve, the only part of the plant not affine in q̄) and
        the rest is linear in the plant's matrices. None where that form does
        not hold: a digital loop, a controller feed-through (the algebraic
        loop), or no ``_coefficient_form``; and it is checked against
        ``loop_matrix``. With it the degree in q̄ of det(M₀ + q̄M₁)·det(sI − M(q̄))
        (``loop_search``)."""
        if self.controller.digital or np.any(self.K.D) or not self._coefficient_form():
            return None
        mass0, mass1, rows0, rows1, explicit0, explicit1, outputs, output_rates = self.model.coefficients(self.velocity)
        r, n = mass0.shape[-1], len(self.model.state_names)
        inside = self._inside

        def closure(AB: np.ndarray) -> np.ndarray:
            CD = outputs + output_rates @ AB
            return self.close(AB[:, :n], AB[:, n:], CD[:, :n], CD[:, n:])

        zeros = np.zeros((r, explicit0.shape[-1]))
        X0 = closure(np.concatenate([zeros, explicit0]))
        X1 = closure(np.concatenate([zeros, explicit0 + explicit1])) - X0
        n_in, K = inside.size, self.K
        W = np.zeros((X0.shape[0], r))
        W[np.searchsorted(inside, np.arange(r)), np.arange(r)] = 1.0
        W[n_in:] = K.B @ output_rates[self._y, :r]
        P = np.zeros((explicit0.shape[-1], X0.shape[0]))
        P[inside, np.arange(n_in)] = 1.0
        P[n + self._u, n_in:] = K.C

        def matrix(q: np.ndarray) -> np.ndarray:
            """M at q̄ (k,)."""
            x = np.asarray(q, dtype=float)[..., None, None]
            return X0 + x * X1 + W @ (np.linalg.solve(mass0 + x * mass1, rows0 + x * rows1) @ P)

        def mass_determinant(q: np.ndarray) -> np.ndarray:
            return determinant(mass0 + np.asarray(q, dtype=float)[..., None, None] * mass1)

        check = np.array([0.0, 0.37 * max(self.velocity, 1.0)])
        expected = self.loop_matrix(check)
        if not np.allclose(matrix(check), expected, rtol=1e-10, atol=1e-12 * np.abs(expected).max()):
            return None
        # rows of the pencil [[sI - X0 - q X1, -W], [-(R0 + q R1) P, M0 + q M1]] that depend on q
        degree = np.count_nonzero(np.any(X1 != 0, axis=1)) + np.count_nonzero(
            np.any(np.concatenate([rows1 @ P, mass1], axis=1) != 0, axis=1)
        )
        return AffineLoop(matrix, int(degree), mass_determinant)

    def feedthrough_loop(self, matrix: Callable[[np.ndarray], np.ndarray]) -> AffineLoop | None:
        """A continuous loop whose controller has a feed-through: its matrix,
        the degree bound and the factor δ(q̄) that make δ(q̄)·det(sI − M(q̄)) a
        polynomial in q̄ (``loop_search``). In the loop's pencil (states,
        commands and sensor signals as unknowns) only the mass rows and the
        explicit rows that move with q̄ depend on q̄; its leading coefficient in
        s is δ(q̄) = det(M₀ + q̄M₁)·det(I − D_c D(q̄)), D(q̄) the plant's
        feed-through from the driven inputs to the read outputs. The scan's
        check node tests the form.

        The matrix is built from the model's coefficients where that form
        holds (``_coefficient_plant``, checked against the plant's matrices): the
        loop part's rows and columns of the plant are affine in q̄ plus the
        mass block's solve, and the algebraic loop is closed on them. Else
        ``matrix`` (from the plant's matrices). None for a digital loop."""
        if self.controller.digital:
            return None
        self.loop_part()
        mass0, mass1, _, _, _, explicit1, _, _ = self.model.coefficients(self.velocity)
        r = mass0.shape[-1]
        if not np.all(self.loop[:r]):
            return None
        inside = self._inside
        moving = np.count_nonzero(np.any(explicit1[inside[inside >= r] - r] != 0, axis=1))
        identity, Dc = np.eye(len(self.u_cols)), self.K.D
        plant = self._coefficient_plant()
        if plant is None:
            loop_matrix = matrix

            def feedthrough(q: np.ndarray) -> np.ndarray:
                return self.plant(q)[3][..., self._y[:, None], self._u]

        else:
            last = {}  # the interpolation asks for M and δ at the same nodes: D(q̄) of the last M

            def loop_matrix(q: np.ndarray) -> np.ndarray:
                q = np.asarray(q, dtype=float)
                parts = plant(q)
                last.clear()
                last[q.tobytes()] = parts[3]
                return self.close_part(*parts)

            def feedthrough(q: np.ndarray) -> np.ndarray:
                D = last.get(q.tobytes())
                return plant(q)[3] if D is None else D.reshape(*q.shape, *D.shape[-2:])

        def mass_determinant(q: np.ndarray) -> np.ndarray:
            q = np.asarray(q, dtype=float)
            return determinant(mass0 + q[..., None, None] * mass1) * np.linalg.det(identity - Dc @ feedthrough(q))

        return AffineLoop(loop_matrix, int(r + moving), mass_determinant)

    def _coefficient_form(self) -> bool:
        """Whether the loop part can be built from the model's coefficients
        alone: every implicit state (the mass rows) is in the loop, and the
        explicit rows of the states outside it neither depend on the loop's
        states and driven inputs nor move with q̄ (the kernel tests the loop
        part, and the states outside keep their q̄ = 0 eigenvalues)."""
        self.loop_part()
        mass0, _, _, _, explicit0, explicit1, _, _ = self.model.coefficients(self.velocity)
        r, n = mass0.shape[-1], len(self.model.state_names)
        if not np.all(self.loop[:r]):
            return False
        outside = self._outside_index
        rows = outside[outside >= r] - r
        columns = np.concatenate([self._inside, n + self._u])
        return not (
            np.any(explicit0[np.ix_(rows, columns)])
            or np.any(explicit1[np.ix_(rows, columns)])
            or np.any(explicit1[np.ix_(rows, outside)])
        )

    def _coefficient_plant(self) -> Callable | None:
        """q̄ (psf, any shape) → the loop part's (A, B_u, C_y, D_yu) from the model's
        coefficients: [A B] and [C D] restricted to the loop's states, driven
        inputs and read outputs are G₀ + q̄G₁ and H₀ + q̄H₁ plus the mass
        block's solve T(q̄) = (M₀ + q̄M₁)⁻¹(R₀ + q̄R₁) in the implicit rows
        (and through the output rates in [C D]). None where that form does not
        hold (``_coefficient_form``, or a mismatch with the plant's matrices at
        two check q̄)."""
        if not self._coefficient_form():
            return None
        mass0, mass1, rows0, rows1, explicit0, explicit1, outputs, output_rates = self.model.coefficients(self.velocity)
        r, n = mass0.shape[-1], len(self.model.state_names)
        inside, y = self._inside, self._y
        columns = np.concatenate([inside, n + self._u])
        zeros = np.zeros((r, explicit0.shape[-1]))
        AB0, AB1 = np.concatenate([zeros, explicit0]), np.concatenate([zeros, explicit1])
        # [A B; C D] of the loop part = Z0 + q̄ Z1 + S T(q̄): S puts T in the implicit rows and through the output rates
        Z0 = np.concatenate([AB0[inside], outputs[y] + output_rates[y] @ AB0])[:, columns]
        Z1 = np.concatenate([AB1[inside], output_rates[y] @ AB1])[:, columns]
        n_in = inside.size
        S = np.zeros((n_in + y.size, r))
        S[np.searchsorted(inside, np.arange(r)), np.arange(r)] = 1.0
        S[n_in:] = output_rates[y, :r]
        R0, R1 = rows0[:, columns], rows1[:, columns]

        def plant(q: np.ndarray):
            x = q[..., None, None]
            Z = Z0 + x * Z1 + S @ np.linalg.solve(mass0 + x * mass1, R0 + x * R1)
            return Z[..., :n_in, :n_in], Z[..., :n_in, n_in:], Z[..., n_in:, :n_in], Z[..., n_in:, n_in:]

        check = np.array([0.0, 0.37 * max(self.velocity, 1.0)])
        A, B, C, D, _ = self.plant(check)
        expected = self._restricted(A, B, C, D)
        for got, want in zip(plant(check), expected, strict=True):
            if not np.allclose(got, want, rtol=1e-10, atol=1e-12 * max(np.abs(want).max(), 1e-300)):
                return None
        return plant

    def loop_matrix(self, q: ArrayLike, factors: ArrayLike | None = None) -> np.ndarray:
        """State matrix of the loop part (continuous, or the transition matrix when digital)."""
        A, B, C, D, _ = self.plant(q)
        return self.close(A, B, C, D, factors)

    def close(
        self, A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, factors: ArrayLike | None = None
    ) -> np.ndarray:
        """The loop part's closed-loop state matrix from the plant's matrices (``factors`` on the commands)."""
        return self.close_part(*self._restricted(A, B, C, D), factors)

    def _restricted(self, A, B, C, D):
        """The plant's matrices restricted to the loop's states, driven inputs and read outputs."""
        inside = self._inside
        A = A[..., inside[:, None], inside]
        B = B[..., inside[:, None], self._u]
        C = C[..., self._y[:, None], inside]
        D = D[..., self._y[:, None], self._u]
        return A, B, C, D

    def close_part(
        self, A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, factors: ArrayLike | None = None
    ) -> np.ndarray:
        """The loop part's closed-loop state matrix from the plant's restricted matrices (``_restricted``)."""
        if self.controller.digital:
            A, B = zoh(A, B, self.controller.dt, batched=True)
        K = self.K
        if factors is None and self._static_free:
            return self._assembled(A, B, C, D, None, K.C)
        if factors is None:  # the algebraic loop: v = L⁻¹ (D_c C x + C_c x_c), L = I − D_c D
            try:
                inverse = np.linalg.inv(np.eye(K.D.shape[0]) - K.D @ D)
            except np.linalg.LinAlgError:
                inverse = None  # close_arrays refuses it below, naming the controller
            if inverse is not None:
                Vx = inverse @ (K.D @ C)
                return A + B @ Vx if not K.order else self._assembled(A, B, C, D, Vx, inverse @ K.C)
        m = len(self.u_cols)
        Acl, *_ = close_arrays(A, B, C, D, self.K, list(range(m)), list(range(C.shape[-2])), factors, outputs=False)
        return Acl

    def _assembled(self, A, B, C, D, Vx, Vc) -> np.ndarray:
        """[[A + B V_x, B V_c], [B_c (C + D V_x), A_c + B_c D V_c]]: the closed loop of
        commands v = V_x x + V_c x_c (V_x None: zero, no controller feed-through)."""
        K = self.K
        n, order = A.shape[-1], K.order
        out = np.empty((*np.broadcast_shapes(A.shape[:-2], C.shape[:-2]), n + order, n + order))
        out[..., :n, :n] = A if Vx is None else A + B @ Vx
        out[..., :n, n:] = B @ Vc
        out[..., n:, :n] = K.B @ (C if Vx is None else C + D @ Vx)
        out[..., n:, n:] = K.A + K.B @ D @ Vc
        return out

    def eigenvalues(self, q: ArrayLike, factors: ArrayLike | None = None) -> np.ndarray:
        """Loop-part eigenvalues in the s-plane, (..., n_loop)."""
        values = _eigvals(self.loop_matrix(q, factors))
        return s_plane(values, self.controller.dt) if self.controller.digital else values

    def outside_growth(self, A: np.ndarray, outside: np.ndarray) -> np.ndarray:
        """Largest real part of the eigenvalues outside the loop (the plant's own), batched."""
        if not outside.any():
            return np.full(A.shape[:-2], -np.inf)
        index = np.nonzero(outside)[0]
        block = A[..., index[:, None], index]
        flat = block.reshape(-1, index.size, index.size)
        cached, growth = self._outside
        # the block does not depend on q for the BACT model: one eigenvalue call, checked not assumed
        if cached is None or cached.shape != flat.shape[1:] or not np.all(flat == cached):
            if np.all(flat == flat[0]):
                growth = float(_eigvals(flat[0]).real.max())
                self._outside = (flat[0].copy(), growth)
            else:
                return _eigvals(block).real.max(axis=-1)
        return np.full(A.shape[:-2], growth)

    def evaluate(self, q: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """The growth rate (1/s, minus ``MARGINAL_GROWTH``) and the loop part's s-plane eigenvalues at q̄;
        at a q̄ where the loop is not well posed (I − D_c D(q̄) singular: a pole passes through
        infinity), or exactly on a mass singularity (the plant's mass solve fails), every
        eigenvalue is +inf, unstable."""
        try:
            A, B, C, D, outside = self.plant(q)
            closed = self.close(A, B, C, D)
        except (IllPosedLoop, np.linalg.LinAlgError):
            # (found by review: Brent's search of a loop past a near-singular structural mass met a
            # q̄ whose mass solve is singular in working precision, and the LinAlgError escaped)
            if np.ndim(q) == 0 or np.size(q) == 1:
                n = int(self.loop_part().sum()) + self.K.order
                values = np.full((*np.shape(q), n), complex(np.inf, 0.0))
                return np.full(np.shape(q), np.inf), values
            parts = [self.evaluate(np.asarray(q).reshape(-1)[k : k + 1]) for k in range(np.size(q))]
            growth = np.concatenate([part[0] for part in parts]).reshape(np.shape(q))
            return growth, np.concatenate([part[1] for part in parts]).reshape(*np.shape(q), -1)
        values = _eigvals(closed)
        if self.controller.digital:
            values = s_plane(values, self.controller.dt)
        # the poles on the boundary take no part: a chain of integrators' members too, which rounding
        # splits past the marginal band (found on a machine where that was flutter at 22 psf)
        split = split_members(values, MARGINAL_GROWTH, digital_scale(self.controller.dt))
        inside = np.where(split, -np.inf, values.real).max(axis=-1)
        growth = np.maximum(inside, self.outside_growth(A, outside))
        return growth - MARGINAL_GROWTH, values

    def __call__(self, q) -> np.ndarray:
        return self.evaluate(q)[0]


def _eigvals(matrices: np.ndarray) -> np.ndarray:
    """Eigenvalues of a batch; a matrix with non-finite entries (at the
    apparent-mass singularity) gets +inf, that is unstable."""
    finite = np.all(np.isfinite(matrices), axis=(-2, -1))
    if np.all(finite):
        return np.linalg.eigvals(matrices)
    values = np.full(matrices.shape[:-1], np.inf, dtype=complex)
    values[finite] = np.linalg.eigvals(matrices[finite])
    return values


#: The scan grid is evaluated in chunks of this many q̄, up to the first unstable sample.
SCAN_CHUNK = 40


def scan_until_unstable(evaluate: Callable, grid: np.ndarray, chunk: int = SCAN_CHUNK) -> tuple:
    """``evaluate(part)`` → (growth, *extras) on chunks of ``grid`` from its start until a
    chunk holds a positive growth: (grid, growth, *extras) cut after the first positive
    sample (the whole grid if none is), for ``first_crossing``, which looks no further."""
    parts = []
    for start in range(0, grid.size, chunk):
        parts.append(evaluate(grid[start : start + chunk]))
        if np.any(parts[-1][0] > 0):
            break
    columns = [np.concatenate(column) for column in zip(*parts, strict=True)]
    positive = np.nonzero(columns[0] > 0)[0]
    end = int(positive[0]) + 1 if positive.size else grid.size
    return (grid[:end], *(column[:end] for column in columns))


class _FirstScan:
    """The scan of ``first_crossing``, evaluated in chunks from the start of
    the grid up to its first positive sample: ``grid`` is the scan grid cut
    there (``first_crossing`` looks no further), ``values`` the growth on it;
    called with that grid, it answers from them."""

    def __init__(self, growth: LoopGrowth, grid: np.ndarray) -> None:
        self.growth = growth
        self.grid, self.values, eigenvalues = scan_until_unstable(growth.evaluate, grid)
        #: The loop part's eigenvalues on ``grid`` (for following the modes).
        self.eigenvalues = eigenvalues

    def __call__(self, q: np.ndarray) -> np.ndarray:
        if q is self.grid:
            return self.values
        return self.growth(q)


def closed_loop_flutter_point(
    model: Model,
    controller: Controller,
    velocity_fps: float = 400.0,
    q_max_psf: float = 1000.0,
    points: int = 201,
    rtol: float = 1e-6,
) -> ClosedLoopFlutterPoint:
    """The lowest q̄ (psf) in [0, ``q_max_psf``] at which the closed loop is
    unstable, at one speed (fps), to a relative tolerance ``rtol``; its
    frequency is that of the unstable closed-loop pole, its mode the
    open-loop pole that pole continues. The grid of ``points`` samples sets
    the resolution (a crossing that turns back within less than a grid step
    may be missed); ``loop_search`` finds it, and what that does not settle
    is searched on every grid sample (Brent).
    The apparent-mass singularity is reported as in the open loop."""
    velocity = check_scalar("velocity_fps", velocity_fps)
    q_max, points, rtol = check_search(q_max_psf, points, rtol)
    check_controller(controller)
    common = {"controller": controller.source, "sample_period_s": controller.dt}
    try:
        prepared = _prepared(model, controller, velocity)
    except np.linalg.LinAlgError:
        if not structural_mass_singular(model, velocity):
            raise
        return ClosedLoopFlutterPoint(
            velocity, 0.0, math.nan, "mass-singularity", "-", complex(math.inf, 0.0), q_max, **common
        )
    singular = prepared.singularity(q_max, int(points), rtol)
    modes = prepared.modes() if singular is None else None
    if modes is not None:
        found = loop_search.search(prepared.evaluator, modes, q_max, int(points), rtol)
        if found is not None:
            if math.isnan(found.q_psf):
                return ClosedLoopFlutterPoint(
                    velocity, math.nan, math.nan, "none", "-", complex(math.nan, math.nan), q_max, **common
                )
            return _pole(prepared, found, q_max, common)
    return _sampled_point(prepared.growth, np.linspace(0.0, q_max, int(points)), singular, rtol, common)


class _Prepared:
    """What a closed-loop flutter search at one speed needs before its first
    q̄: the loop, its evaluator, the loop's eigenvalues at q̄ = 0 (None if
    unstable there), their names and roots in the evaluator's plane (on
    first use), and the plant's mass singularity for each grid (a plant
    property)."""

    def __init__(self, model: Model, controller: Controller, velocity: float) -> None:
        if structural_mass_singular(model, velocity):  # (to working precision: a mass singularity at q̄ = 0)
            raise np.linalg.LinAlgError("the structural mass is singular to working precision")
        self.growth = growth = LoopGrowth(model, controller, velocity)
        self.model, self.velocity = model, velocity
        A, _, _, _, outside = growth.plant(np.float64(0.0))
        self.outside_block = A[np.ix_(outside, outside)].copy()
        own = float(growth.outside_growth(A, outside))
        start = _eigvals(growth.loop_matrix(np.float64(0.0)))
        affine = growth.affine_loop() or growth.feedthrough_loop(self._matrix)
        if affine is not None:
            self.evaluator = loop_search.LoopEvaluator(
                affine.matrix, 0.0, MARGINAL_GROWTH, affine.degree, affine.mass_determinant, size=start.size
            )
        else:  # a digital loop: the plant's loop part from the coefficients where it can, then its ZOH
            plant = growth._coefficient_plant() if controller.digital else None
            matrix = self._matrix if plant is None else lambda q: growth.close_part(*plant(np.asarray(q, dtype=float)))
            self.evaluator = loop_search.LoopEvaluator(matrix, controller.dt, MARGINAL_GROWTH, size=start.size)
        plane = s_plane(start, controller.dt) if controller.digital else start
        # a multiple pole on the boundary (a chain of integrators), which rounding splits past the
        # kernel's shift: the sampled search, whose growth leaves such poles out (``evaluate``)
        scale = digital_scale(controller.dt)
        boundary = on_boundary(plane, MARGINAL_GROWTH, scale)
        members = plane[boundary]
        apart = np.abs(members[:, None] - members[None, :])[~np.eye(members.size, dtype=bool)]
        multiple = members.size > 1 and bool(np.any(apart <= split_spread(plane, scale)))
        stable = own < 0 and np.all(np.isfinite(start)) and plane.real.max() <= MARGINAL_GROWTH
        self.start = start if stable and not multiple else None
        self._names: tuple[str, ...] | None = None
        self._modes = None
        self._singular: dict[tuple, float | None] = {}

    def _matrix(self, q: np.ndarray) -> np.ndarray:
        """The loop part's matrix at q̄ (k,); ``Unsettled`` when the plant's states outside the loop move with q̄."""
        A, B, C, D, outside = self.growth.plant(q)
        if outside.sum() ** 2 != self.outside_block.size:
            raise loop_search.Unsettled  # the loop grew (checked, not assumed): the sampled search
        if outside.any() and not np.all(A[..., outside[:, None] & outside[None, :]] == self.outside_block.reshape(-1)):
            raise loop_search.Unsettled  # the sampled search handles a moving outside block
        return self.growth.close(A, B, C, D)

    def modes(self):
        """The q̄ = 0 roots for ``loop_search.search`` (None if the loop is unstable there, or they do not match)."""
        if self.start is None:
            return None
        if self._modes is None:
            self._modes = loop_search.start_modes(self.evaluator, self.start, self.names()) or False
        return self._modes or None

    def names(self) -> tuple[str, ...]:
        """The name of each q̄ = 0 eigenvalue (``start`` order): the open-loop pole it continues."""
        if self._names is None:
            closing, names = _closing(self.growth, CLOSING_STEPS, ties=False)  # (the point's hot path)
            values = self.start
            if self.growth.controller.digital:
                values = s_plane(values, self.growth.controller.dt)
            columns = assignment(np.abs(values[:, None] - closing[-1][None, :]))
            self._names = tuple(names[column] for column in columns.tolist())
        return self._names

    def singularity(self, q_max: float, points: int, rtol: float) -> float | None:
        key = (q_max, points, rtol)
        if key not in self._singular:
            self._singular[key] = mass_singularity(self.model, np.linspace(0.0, q_max, points), self.velocity, rtol)
        return self._singular[key]


#: The model's cache (``Model.cache``) of prepared searches: (controller's contents, speed) → _Prepared,
#: the latest few.
PREPARED = "closed-loop flutter: prepared searches"
_PREPARED_LOOPS = 8


def _prepared(model: Model, controller: Controller, velocity: float) -> _Prepared:
    loops = model.cache(PREPARED)
    key = (_fingerprint(controller), velocity)
    entry = loops.get(key)
    if entry is None:
        entry = _Prepared(model, controller, velocity)
        if len(loops) >= _PREPARED_LOOPS:
            loops.pop(next(iter(loops)))
        loops[key] = entry
    return entry


def _fingerprint(controller: Controller) -> tuple:
    """The controller's contents (its arrays by value: an array changed in place is a new controller)."""
    arrays = tuple((array.shape, array.tobytes()) for array in (controller.A, controller.B, controller.C, controller.D))
    return (controller.inputs, controller.outputs, controller.dt, controller.delay_samples, controller.source, arrays)


def _pole(prepared: _Prepared, found: loop_search.Crossing, q_max: float, common: dict) -> ClosedLoopFlutterPoint:
    """The point from the kernel's crossing: the pole in the s-plane, its kind and its name."""
    dt = prepared.growth.controller.dt
    eigenvalue = complex(s_plane(np.array([found.mu]), dt)[0]) if dt > 0 else found.mu
    if eigenvalue.imag < 0:
        eigenvalue = eigenvalue.conjugate()  # the upper member of a pair
    scale = max(float(np.abs(prepared.start).max()), abs(eigenvalue), 1.0)
    if dt > 0:
        scale = max(float(np.abs(s_plane(prepared.start, dt)).max()), abs(eigenvalue), 1.0)
    divergence = abs(eigenvalue.imag) <= 1e-9 * scale
    frequency_hz = 0.0 if divergence else abs(eigenvalue.imag) / (2 * np.pi)
    kind = "divergence" if divergence else "flutter"

    def matrix() -> np.ndarray:  # the loop part's matrix at the crossing: the kernel's last evaluation
        try:
            return prepared.evaluator.matrix_at(found.q_psf)
        except (loop_search.Unsettled, np.linalg.LinAlgError):
            return prepared.growth.loop_matrix(np.float64(found.q_psf))

    mode = _participation_name(prepared.growth, found.q_psf, eigenvalue, prepared.names()[found.column], matrix)
    z = complex(found.mu if found.mu.imag >= 0 else found.mu.conjugate()) if dt > 0 else None
    return ClosedLoopFlutterPoint(
        prepared.velocity, found.q_psf, frequency_hz, kind, mode, eigenvalue, q_max, **common, z=z
    )


def _sampled_point(growth: LoopGrowth, grid: np.ndarray, singular, rtol: float, common: dict) -> ClosedLoopFlutterPoint:
    """The search on every grid sample (``first_crossing``: coarse scan, hump refinement, Brent)."""
    q_max = float(grid[-1])
    velocity = growth.velocity
    scan = _FirstScan(growth, grid)
    crossing = 0.0 if scan.values[0] > 0 else first_crossing(scan, scan.grid, rtol)
    if singular is not None and (crossing is None or singular <= crossing * (1 + 10 * rtol)):
        return ClosedLoopFlutterPoint(
            velocity, singular, math.nan, "mass-singularity", "-", complex(math.inf, 0.0), q_max, **common
        )
    if crossing is None:
        return ClosedLoopFlutterPoint(
            velocity, math.nan, math.nan, "none", "-", complex(math.nan, math.nan), q_max, **common
        )
    return _critical_pole(growth, scan, crossing, q_max, common, rtol)


def _critical_pole(
    growth: LoopGrowth, scan: _FirstScan, q: float, q_max: float, common: dict, rtol: float
) -> ClosedLoopFlutterPoint:
    """The unstable pole at the crossing q̄: kind, frequency, and the
    open-loop pole it continues (followed along the scan from q̄ = 0). The
    pole is taken just past the crossing, at q̄(1 + 2 rtol), where it is
    the unstable one: at q̄ itself (within rtol of the crossing) a marginal
    pole (a controller's exact integrator) may still lie to its right."""
    dt = growth.controller.dt
    past = q * (1 + 2 * rtol) if q > 0 else q
    A, *_, outside = growth.plant(np.float64(past))  # (the plant's own poles just past the crossing too)
    closing, names = _closing(growth, CLOSING_STEPS)
    below = scan.grid < q
    rows = [closing, scan.eigenvalues[below][1:], growth.eigenvalues(np.array([past]))]
    last = track_modes(np.concatenate(rows, axis=0))[-1]
    scale = max(float(np.abs(last).max(initial=0.0)), 1.0)
    # (a chain of integrators' poles, split past the marginal band, are not the crossing one: found by review)
    split = split_members(last, MARGINAL_GROWTH, digital_scale(dt))
    key = np.where(split, -np.inf, last.real + 1e-12 * scale * np.sign(last.imag))
    index = int(np.argmax(key))  # the upper member of a pair
    eigenvalue = complex(last[index])
    mode = _participation_name(growth, past, eigenvalue, names[index])
    if float(growth.outside_growth(A, outside)) > eigenvalue.real:  # a plant pole the loop does not reach
        index_out = np.nonzero(outside)[0]
        own = np.linalg.eigvals(A[np.ix_(index_out, index_out)])
        eigenvalue, mode = complex(own[np.argmax(own.real)]), _outside_mode(growth, outside, q)
    divergence = abs(eigenvalue.imag) <= 1e-9 * scale
    frequency_hz = 0.0 if divergence else abs(eigenvalue.imag) / (2 * np.pi)
    kind = "divergence" if divergence else "flutter"
    z = complex(np.exp(eigenvalue * dt)) if dt > 0 else None
    return ClosedLoopFlutterPoint(growth.velocity, q, frequency_hz, kind, mode, eigenvalue, q_max, **common, z=z)


def _outside_mode(growth: LoopGrowth, outside: np.ndarray, q: float) -> str:
    """The name of an unstable plant pole outside the loop at q̄ (psf): the
    open-loop flutter mode where the wing is outside the loop (the loop does
    not move it, so its flutter is the open loop's), else "plant"."""
    from bact_symbolic.analysis.flutter import flutter_point

    wing = [growth.model.state_names.index(name) for name in growth.model.aeroelastic_states]
    if not np.all(outside[wing]):
        return "plant"
    point = flutter_point(growth.model, growth.velocity)
    same = point.kind in ("flutter", "divergence") and abs(point.q_psf - q) <= 1e-5 * max(q, 1.0)
    return point.mode if same else "plant"


def _participation_name(
    growth: LoopGrowth, q: float, eigenvalue: complex, continued: str, matrix: Callable[[], np.ndarray] | None = None
) -> str:
    """The critical pole's name checked against its participation factors
    |x_s y_s| in the loop part at q̄ (psf): the continued name where the
    controller's states take half part or more exactly when the name is
    "controller". Otherwise the continuation crossed an ambiguous meeting of
    roots (two real roots that join on the real axis and split again) and the
    participation decides: "controller", or the plant pole named by the
    in-vacuo rule (``modes.participation_base``) over the plant's states, an
    extra state taking the name the legends give it (its actuator's, a wing
    state's own, else "plant"). ``matrix()``: the loop part's matrix at q̄,
    where there is a cheaper way to it than ``loop_matrix``."""
    plant_states = int(growth.loop_part().sum())
    if growth.K.order == 0:
        return continued  # a static gain has no states: no pole is the controller's, and the check is void
    dt = growth.controller.dt
    matrix = growth.loop_matrix(np.float64(q)) if matrix is None else matrix()
    target = complex(np.exp(eigenvalue * dt)) if dt > 0 else eigenvalue
    right, left = _eigenvectors(matrix, target)
    share = np.abs(right * left)
    total = share.sum()
    if not np.isfinite(total) or total == 0:
        return continued
    controller = float(share[plant_states:].sum() / total)
    if (controller >= 0.5) == (continued == "controller"):
        return continued
    if controller >= 0.5:
        return "controller"
    model = growth.model
    states = growth.states[:plant_states]
    coordinates = [c for c in model.coordinate_names if c in states and f"{c}_dot" in states]
    every = list(model.coordinate_names)
    mass = np.diagonal(model.second_order(0.0, growth.velocity)["M_s"])[[every.index(c) for c in coordinates]]
    part = (slice(None, plant_states), None)
    base, extras = participation_base(right[part][None], states, coordinates, mass[None], left[part][None])
    chosen = int(base[0, 0])
    if chosen < len(coordinates):
        return model.coordinate_labels.get(coordinates[chosen], coordinates[chosen])
    state = extras[chosen - len(coordinates)]
    actuator = next((f"{s} actuator" for s, pair in surface_states(model).items() if state in pair), None)
    return actuator or (state if state in model.aeroelastic_states else "plant")


@functools.cache
def _start(n: int) -> np.ndarray:
    """A generic start for inverse iteration, (2, n, 1) (for the right and the left
    problem): unit-modulus entries in irrational turns of each other, so that no
    eigenvector of a structured matrix is orthogonal to it (a vector of ones is to (1, -1))."""
    start = np.exp(2j * np.pi * 0.6180339887498949 * np.arange(n) ** 2)
    return np.ascontiguousarray(np.broadcast_to(start[:, None], (2, n, 1)))


def _eigenvectors(matrix: np.ndarray, value: complex) -> tuple[np.ndarray, np.ndarray]:
    """The right eigenvector x and the left one y (yᵀA = λyᵀ), (n,) each, of
    ``matrix`` for its eigenvalue λ nearest ``value`` (within rtol of it):
    one step of inverse iteration each, shifted off ``value`` by 1e-10 of its
    size, from a generic start b. The step checks itself: the residual of
    x/‖x‖∞ is (A − μ)x/‖x‖∞ = b/‖x‖∞, of size 1/‖x‖∞; where it is not below
    1e-5 of A's size (the start nearly orthogonal to the eigenvector, or a
    singular shift) they come from ``scipy.linalg.eig``."""
    n = matrix.shape[-1]
    shifted = matrix - (value + 1e-10 * max(abs(value), 1.0) * (1 + 1j)) * np.eye(n)
    try:
        vectors = np.linalg.solve(np.stack([shifted, shifted.T]), _start(n))[..., 0]
    except np.linalg.LinAlgError:
        vectors = None
    if vectors is not None and np.abs(vectors).max(axis=1).min() * 1e-5 * (np.abs(matrix).max() * n + abs(value)) >= 1:
        return vectors[0], vectors[1]
    import scipy.linalg

    values, lefts, rights = scipy.linalg.eig(matrix, left=True, right=True)
    k = int(np.argmin(np.abs(values - value)))
    return rights[:, k], lefts[:, k].conj()


def closed_loop_stable_ranges(
    model: Model, controller: Controller, point: ClosedLoopFlutterPoint, points: int = 201, rtol: float = 1e-6
) -> tuple[tuple[float, float], ...]:
    """The q̄ ranges (psf) of [0, q_max] in which the closed loop is stable at the speed of
    ``point`` (its ``closed_loop_flutter_point``): up to that point, and any above it where the loop
    is stable again (a loop unstable wind-off may be stable higher up, and a stable one turn
    unstable in a band only; found by review: the first instability was all any command said).
    Above the point, the growth rate is sampled on the grid of ``points`` (a band narrower than
    a step may be missed) and each change of sign refined by Brent's method to ``rtol``; the
    ranges end at the plant's mass singularity, past which the model is not valid."""
    from bact_symbolic.analysis.solvers import brent_root

    q_max, velocity = float(point.q_max_psf), float(point.velocity_fps)
    if point.kind == "none":
        return ((0.0, q_max),)
    ranges = [(0.0, float(point.q_psf))] if point.q_psf > 0 else []
    if point.kind not in ("flutter", "divergence"):
        return tuple(ranges)
    grid = np.linspace(0.0, q_max, int(points))
    prepared = _prepared(model, controller, velocity)  # (the point's own: its loop and mass singularity)
    singular = prepared.singularity(q_max, int(points), rtol)
    top = q_max if singular is None else float(singular)
    growth = prepared.growth
    start = float(point.q_psf) * (1 + 2 * rtol)
    above = grid[(grid > start) & (grid < top)]
    x = np.concatenate([[start], above, [top * (1 - 2 * rtol)] if top > start else []])
    if x.size < 2:
        return tuple(ranges)
    g = np.asarray(growth(x), dtype=float)

    def scalar(q: float) -> float:
        return float(np.asarray(growth(np.array([q])))[0])

    # (found by review: where the search's point and this growth disagree, a rounding's flicker,
    # Brent was handed an interval without a change of sign; each change is confirmed first)
    stable = scalar(float(x[0])) <= 0
    begin = float(x[0]) if stable else None
    for k in range(1, x.size):
        if (g[k] <= 0) == stable:
            continue
        a, b = float(x[k - 1]), float(x[k])
        # (where the batch and the single evaluation differ by rounding, the sample decides)
        edge = brent_root(scalar, a, b, xtol=rtol * b, rtol=rtol) if (scalar(a) <= 0) != (scalar(b) <= 0) else b
        if stable:
            ranges.append((begin, edge))
        else:
            begin = edge
        stable = not stable
    if stable:
        ranges.append((begin, top))
    merged: list[tuple[float, float]] = []
    for low, high in ranges:  # (ranges that touch within the tolerance are one)
        if merged and low <= merged[-1][1] * (1 + 4 * rtol):
            merged[-1] = (merged[-1][0], max(high, merged[-1][1]))
        elif high > low:
            merged.append((low, high))
    return tuple(merged)


def plant_mass_singularity(
    model: Model, controller: Controller, point: ClosedLoopFlutterPoint, points: int = 201, rtol: float = 1e-6
) -> float | None:
    """The plant's apparent-mass singularity (psf) in [0, q_max] at the speed of ``point``, where
    ``closed_loop_stable_ranges`` ends its ranges (the model is not valid past it); None if there is none."""
    if point.kind == "mass-singularity":  # (the point is the singularity; at 0 psf a singular structure)
        return float(point.q_psf)
    prepared = _prepared(model, controller, float(point.velocity_fps))
    return prepared.singularity(float(point.q_max_psf), int(points), rtol)


def closed_loop_flutter_boundary(
    model: Model,
    controller: Controller,
    velocities_fps: Sequence[float] | np.ndarray,
    q_max_psf: float = 1000.0,
    points: int = 201,
    rtol: float = 1e-6,
    progress: bool = False,
) -> FlutterBoundary:
    """``closed_loop_flutter_point`` at each speed (fps), as a ``FlutterBoundary``
    of ``ClosedLoopFlutterPoint``s; ``progress`` shows a bar on stderr."""
    return sweep(
        lambda v: closed_loop_flutter_point(model, controller, v, q_max_psf, points, rtol),
        velocities_fps,
        progress,
        "closed-loop flutter boundary",
    )


def _named_blocks(
    model: Model, controller: Controller, q_psf: float, velocity_fps: float, loop
) -> tuple[np.ndarray, tuple[str, ...]]:
    """The closed loop's eigenvalues (s, or z when digital), each as its block's eigenvalue and
    with a name: those of the loop part by the open-loop pole each continues (as the V-g and
    root-locus legends name them; the flutter point's name may differ where its participation
    factors overrule the continuation, ``_participation_name``), the others by their block
    (``analysis.named_eigenvalues``: an undriven actuator, the turbulence filter, whose double
    pole the whole matrix splits by rounding). ``loop``: ``close_loop`` at that condition."""
    from bact_symbolic.analysis import named_eigenvalues as named

    growth = LoopGrowth(model, controller, velocity_fps)
    n = len(model.state_names)
    block = np.concatenate([np.flatnonzero(growth.loop_part()), n + np.arange(growth.K.order)])

    def loop_names(block_values: np.ndarray) -> list[str]:
        tracked, names = _tracked_closed_loop(growth, np.array([float(q_psf)]))
        plane = s_plane(block_values, loop.dt) if loop.digital else block_values
        return named.matched_names(plane, tracked[0], names)

    more = []
    wing = np.array([model.state_names.index(name) for name in model.aeroelastic_states])
    if not np.isin(wing, block).any():
        # the wing outside the loop (a surface that does not move it): its poles are the open loop's, named
        # by mode as the open loop names them (they were named by their states, "h_dot, theta_dot, h, theta")
        from bact_symbolic.analysis.flutter import wing_mode_names

        def wing_names(block_values: np.ndarray) -> list[str]:
            plane = s_plane(block_values, loop.dt) if loop.digital else block_values
            reference, names = wing_mode_names(model, float(q_psf), velocity_fps)
            return named.matched_names(plane, reference, names)

        more.append((wing, wing_names))
    label = named.model_labeller(model, loop.states)
    return named.named_eigenvalues(loop.A, loop.states, label, block, loop_names, more)


def closed_loop_eigenvalues(
    model: Model, controller: Controller, q_psf: float, velocity_fps: float, names: bool = False
) -> ClosedLoopEigenvalues:
    """Every eigenvalue of the closed loop (plant, controller, delay states) at one condition;
    with ``names``, each as its block's eigenvalue and named (``modes``: ``_named_blocks``)."""
    from bact_symbolic.controller.loop import close_loop

    q = check_scalar("q_psf", q_psf, allow_zero=True)
    velocity = check_scalar("velocity_fps", velocity_fps)
    loop = close_loop(model, controller, q, velocity)
    modes = None
    if names:
        values, modes = _named_blocks(model, controller, q, velocity, loop)
    else:
        values = _eigvals(loop.A)
    z = values if loop.digital else None
    s = s_plane(values, loop.dt) if loop.digital else values
    order = np.lexsort((s.real, s.imag, np.abs(s.imag)))
    named_modes = None if modes is None else tuple(modes[k] for k in order)
    at_zero = None if z is None else poles_at_zero(z)[order]
    return ClosedLoopEigenvalues(q, velocity, s[order], None if z is None else z[order], loop.dt, named_modes, at_zero)


# ---------------------------------------------------------------- V-g and root locus


def _open_loop_names(growth: LoopGrowth) -> tuple[np.ndarray, list[str]]:
    """Eigenvalues of the loop part with the controller disconnected, at
    q̄ = 0, each named: the wing's modes as in the open-loop analysis (where
    the loop reaches the wing), an actuator's by its surface, the
    controller's "controller"; any other state of the loop part "plant"."""
    model, velocity = growth.model, growth.velocity
    A = growth.plant(np.float64(0.0))[0]
    inside = [name for name, flag in zip(model.state_names, growth.loop_part(), strict=True) if flag]
    wing = set(model.aeroelastic_states)
    values, names = [], []
    if wing <= set(inside):  # else the wing is outside the loop (a surface that does not move it)
        wing_values, wing_names = mode_names(model, velocity)
        values, names = list(wing_values), list(wing_names)
    else:
        wing = set()
    groups = {f"{s} actuator": states for s, states in surface_states(model).items()}
    rest = [name for name in inside if name not in wing and not any(name in g for g in groups.values())]
    for label, states in [*groups.items(), ("plant", tuple(rest))]:
        index = [model.state_names.index(name) for name in states if name in inside]
        if index:
            block = np.linalg.eigvals(A[np.ix_(index, index)])
            values += list(block)
            names += [label] * block.size
    if growth.K.order:
        block = np.linalg.eigvals(growth.K.A)
        if growth.controller.digital:
            block = s_plane(block, growth.controller.dt)
        values += list(block)
        names += ["controller"] * block.size
    return np.array(values), names


#: Steps of the loop factor from 0 to 1 at q̄ = 0 along which closed-loop poles are named.
CLOSING_STEPS = 21


def _closing(growth: LoopGrowth, steps: int, ties: bool = True) -> tuple[np.ndarray, tuple[str, ...]]:
    """The loop part's eigenvalues at q̄ = 0 as the loop factor rises from 0
    (loop open) to 1 (closed), tracked (``track_modes``, with its ``ties``), (steps, n); and each
    column's name, that of the open-loop pole it starts from."""
    start, names = _open_loop_names(growth)
    factors = np.linspace(0.0, 1.0, steps)[:, None] * np.ones(len(growth.u_cols))
    closing = growth.eigenvalues(np.float64(0.0), factors)  # one plant, the factors batched
    # the open loop's eigenvalues are the named blocks' (equal up to rounding)
    order = assignment(np.abs(start[:, None] - closing[0][None, :]))
    return track_modes(closing[:, order], ties=ties), tuple(names)


def _tracked_closed_loop(growth: LoopGrowth, q: np.ndarray, progress: bool = False):
    """Closed-loop eigenvalues at the q̄ grid, tracked by continuity from the
    open loop: at q̄ = 0 the loop factor rises from 0 to 1, then q̄ rises
    (on the asked grid merged with a fine one). Returns them and the name of
    the open-loop pole each column continues."""
    closing, names = _closing(growth, 101)
    fine = np.linspace(0.0, q[-1], TRACKING_STEPS + 1)[1:]
    grid = np.union1d(q[q > 0], fine)
    values = track_modes(np.concatenate([closing, growth.eigenvalues(grid)], axis=0), progress)
    values = values[closing.shape[0] - 1 :]  # row 0 is q = 0, closed
    index = np.where(q > 0, np.searchsorted(grid, q) + 1, 0)
    return values[index], names


def closed_loop_root_locus(
    model: Model,
    controller: Controller,
    q_psf: Sequence[float] | np.ndarray,
    velocity_fps: float = 400.0,
    progress: bool = False,
) -> RootLocusData:
    """Closed-loop eigenvalues of the loop part (s-plane) against q̄ (psf) at
    one speed (fps), tracked by continuity; each column is named after the
    open-loop pole it continues (wing mode, actuator or controller)."""
    q = _check_q_grid(q_psf)
    growth = LoopGrowth(model, controller, velocity_fps)
    values, names = _tracked_closed_loop(growth, q, progress)
    return RootLocusData(velocity_fps=growth.velocity, q_psf=q, modes=names, eigenvalues=values)


def closed_loop_vg_data(
    model: Model,
    controller: Controller,
    q_psf: Sequence[float] | np.ndarray,
    velocity_fps: float = 400.0,
    progress: bool = False,
) -> VgData:
    """Damping ratio and frequency of the closed-loop poles of the loop part
    against q̄ (psf), as the open-loop V-g has them (``tracked_vg_data``):
    real roots too, a pair by its upper member wherever it is complex."""
    q = _check_q_grid(q_psf)
    growth = LoopGrowth(model, controller, velocity_fps)
    values, names = _tracked_closed_loop(growth, q, progress)
    return tracked_vg_data(growth.velocity, q, values, names)
