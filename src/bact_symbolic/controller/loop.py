"""Plant and controller in one closed loop, continuous or digital.

The plant is the model's x' = A x + B u, y = C x + D u (``Model.matrices``,
batched over conditions); D carries the commands straight to the
accelerations. The controller reads the plant outputs ``controller.inputs``
(y_c) and drives the plant inputs ``controller.outputs``, as
**v = K y_c exactly as written** (no implied minus sign).

Every plant input stays an input r of the closed loop: an input the
controller drives receives v + r (r is a command added at the plant input,
zero in normal operation), the others r alone. With F = diag(f) an optional
factor on each driven signal (f = 1 in normal operation; the margins vary
it), v = F (C_c x_c + D_c y_c) and y_c = C_y x + D_y (r + E v): the
algebraic loop through the plant's D and the controller's D_c is solved
exactly, (I - F D_c D_yu) v = F (D_c C_y x + C_c x_c + D_c D_yr r), and is
refused where that matrix is singular (the loop is not well posed).

Digital (``controller.dt`` > 0): the plant is discretized exactly with a
zero-order hold at dt (inputs held over a sample, outputs sampled); the same
algebra then closes x[k+1] = Φ x[k] + Γ u[k], y[k] = C x[k] + D u[k] with
x_c[k+1] = A_c x_c[k] + B_c y_c[k]; closed-loop stability is |z| < 1. A
computational delay of d samples holds each command d samples before it
reaches the plant: it becomes part of the controller (``delayed``), d·m
extra states, and then no algebraic loop remains.

Outputs of the closed loop: the plant outputs, the total command at each
driven input (the plant input's name), and the surface deflections and rates
(``surface_states``).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from bact_symbolic.controller.file import Controller, check_signals
from bact_symbolic.errors import InputError
from bact_symbolic.model import Model, StateSpaceMatrices

#: I − D_c D is singular where its inverse is this many roundings (times its order) of its entries' size from infinite.
WELL_POSED_ROUNDINGS = 16
EPS = float(np.finfo(float).eps)


class IllPosedLoop(InputError):
    """I - D_c D_plant is singular: the algebraic loop through the feed-throughs has no solution."""


@dataclass(frozen=True)
class ClosedLoop:
    """A closed loop, batched over leading axes: x' = A x + B r, z = C x + D r,
    or x[k+1] = A x[k] + B r[k], z[k] = C x[k] + D r[k] when ``dt`` > 0."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    output_units: dict[str, str]
    dt: float

    @property
    def digital(self) -> bool:
        return self.dt > 0


#: |z| below this is taken as this in ln(z): a pole at z = 0 (a pure delay) stays finite in the s-plane.
SMALLEST_Z = 1e-300


def s_plane(z: ArrayLike, dt: float) -> np.ndarray:
    """z-plane poles as s = ln(z)/dt (1/s, rad/s; |Im s| ≤ π/dt)."""
    z = np.asarray(z, dtype=complex)
    return (np.log(np.maximum(np.abs(z), SMALLEST_Z)) + 1j * np.angle(z)) / dt


#: A digital loop's pole of |z| up to this is z = 0 (its rounding: a delay state nothing feeds back into).
DEADBEAT_Z = 1e-12


def poles_at_zero(z: np.ndarray) -> np.ndarray:
    """Which poles ``z`` of a digital loop are z = 0: those within ``DEADBEAT_Z``, and the k
    smallest beside them where they look like a chain of k poles at 0 that rounding split (a
    delay line nothing feeds back into: found by review, a two-sample delay's pair came out at
    |z| 2.5e-8 and was given an s of rounding). Rounding splits such a chain onto a circle of
    radius about eps^(1/k) times its entries' size: k poles within (16 eps)^(1/k) of 0, their
    moduli within a factor of 2 of each other, are taken as one (distinct fast poles, |z| 1e-4 to
    9e-4, are not; a chain whose entries are far above 1, split wider, is left as rounding gives
    it: a bound scaled by the loop's norm took a large gain's plant poles for a chain, found by review)."""
    size = np.abs(np.asarray(z, dtype=complex))
    at_zero = size <= DEADBEAT_Z
    rest = np.sort(size[~at_zero])
    chain = 0
    for k in range(1, rest.size + 1):
        members = rest[:k]
        if members[-1] > CHAIN_Z:
            break
        if members[-1] <= (16 * EPS) ** (1.0 / k) and members[-1] <= 2.0 * members[0]:
            chain = k
    if chain:
        at_zero |= size <= rest[chain - 1]
    return at_zero


#: ``poles_at_zero`` looks for a split chain among the poles within this |z| of 0.
CHAIN_Z = 1e-2


def digital_scale(dt: float) -> float | None:
    """The scale of a digital loop's s-plane poles for ``stability.on_boundary``: π/dt (None when
    continuous: the largest pole's); its poles at z = 0 lie far beyond, at ln(1e-300)/dt."""
    return math.pi / dt if dt > 0 else None


def delayed(controller: Controller) -> Controller:
    """A digital controller with ``delay_samples`` = d as the equivalent one
    without delay: d further states per output hold each command, and the
    plant receives the oldest (its D is then zero)."""
    d = controller.delay_samples
    if d == 0:
        return controller
    n, m, p = controller.order, len(controller.outputs), len(controller.inputs)
    N = n + d * m
    A = np.zeros((N, N))
    B = np.zeros((N, p))
    C = np.zeros((m, N))
    A[:n, :n], B[:n] = controller.A, controller.B
    A[n : n + m, :n], B[n : n + m] = controller.C, controller.D  # the newest command
    for k in range(1, d):
        A[n + k * m : n + (k + 1) * m, n + (k - 1) * m : n + k * m] = np.eye(m)
    C[:, N - m :] = np.eye(m)
    return Controller(
        controller.inputs, controller.outputs, A, B, C, np.zeros((m, p)), controller.dt, 0,
        controller.source, controller.section, controller.design,
    )  # fmt: skip


def controller_state_names(controller: Controller) -> tuple[str, ...]:
    """Names of the controller's states in the closed loop (its delay states last)."""
    names = [f"controller_{i + 1}" for i in range(controller.order)]
    for k in range(controller.delay_samples):
        names += [f"delay_{k + 1}_{output}" for output in controller.outputs]
    return tuple(names)


def zoh(A: np.ndarray, B: np.ndarray, dt: float, batched: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretization at dt (s): Φ = e^{A dt},
    Γ = ∫₀^dt e^{A s} ds B, batched over leading axes (the matrix exponential
    of [[A, B], [0, 0]] dt: ``scipy.linalg.expm`` per matrix, or ``expm``
    for the whole batch in one call with ``batched``, as the flutter search
    does, on the batch balanced by one diagonal similarity of powers of two;
    the two agree to rounding, 3e-13 relative). Entries below rounding
    (under eps times the largest) are set to zero first (the generated A
    holds some of 1e-24 where the exact value is zero)."""
    n, m = A.shape[-1], B.shape[-1]
    batch = np.broadcast_shapes(A.shape[:-2], B.shape[:-2])
    M = np.zeros((*batch, n + m, n + m), dtype=np.result_type(A, B))
    M[..., :n, :n] = A
    M[..., :n, n:] = B
    flat = (M * dt).reshape(-1, n + m, n + m)
    largest = np.abs(flat).max(axis=(-2, -1), keepdims=True)
    flat = np.where(np.abs(flat) < np.finfo(float).eps * largest, 0.0, flat)
    if batched:
        # a diagonal similarity by powers of two (exact) balances rows and columns: the actuator's
        # stiffness and the command column make the 1-norm 60 times the balanced one, five squarings
        from scipy.linalg import matrix_balance

        size = np.abs(flat).max(axis=0, initial=0.0)
        scale = np.ones(n + m)
        if flat.shape[0] and np.all(np.isfinite(size)):  # (non-finite entries, on a mass singularity, stay so)
            _, (scale, _) = matrix_balance(size, permute=False, separate=True)
        E = expm(flat * (scale[None, :] / scale[:, None])) * (scale[:, None] / scale[None, :])
    else:
        from scipy.linalg import expm as scipy_expm

        E = np.empty_like(flat)
        with _blas_threads().limit(limits=1, user_api="blas"):
            for k, matrix in enumerate(flat):
                E[k] = scipy_expm(matrix)
    E = E.reshape(M.shape)
    return E[..., :n, :n], E[..., :n, n:]


@functools.cache
def _blas_threads():
    """One threadpoolctl controller for the process (finding the libraries takes
    milliseconds, limiting µs). scipy's expm runs with one BLAS thread: a
    threaded BLAS stalls on its 7 x 7 products on a busy machine (10 ms an
    exponential instead of 15 µs on 2 shared cores)."""
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


#: The degree-13 Padé approximant's coefficients and the 1-norm up to which it
#: is exact to rounding (Higham 2005, "The scaling and squaring method for the
#: matrix exponential revisited", Table 2.3).
_PADE_13 = (
    64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0,
    129060195264000.0, 10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0,
    40840800.0, 960960.0, 16380.0, 182.0, 1.0,
)  # fmt: skip
_THETA_13 = 5.371920351148152


def expm(A: np.ndarray) -> np.ndarray:
    """The matrix exponential of a batch A (k, n, n) by scaling and squaring
    with the degree-13 Padé approximant (Higham 2005), in batched numpy
    products: the same algorithm as ``scipy.linalg.expm`` for norms above
    its lower degrees, one call for the batch instead of one per matrix
    (scipy's takes 12 µs a 7 x 7 matrix; here a batch of 50 costs about as
    much as four of those). Each matrix is scaled by its own power of two."""
    b = _PADE_13
    norm = np.abs(A).sum(axis=-2).max(axis=-1)  # the 1-norm
    with np.errstate(divide="ignore"):
        squarings = np.maximum(0, np.ceil(np.log2(norm / _THETA_13))).astype(int)
    X = A / (2.0**squarings)[:, None, None]
    identity = np.eye(A.shape[-1])
    X2 = X @ X
    X4 = X2 @ X2
    X6 = X4 @ X2
    U = X @ (X6 @ (b[13] * X6 + b[11] * X4 + b[9] * X2) + b[7] * X6 + b[5] * X4 + b[3] * X2 + b[1] * identity)
    V = X6 @ (b[12] * X6 + b[10] * X4 + b[8] * X2) + b[6] * X6 + b[4] * X4 + b[2] * X2 + b[0] * identity
    E = np.linalg.solve(V - U, V + U)
    for step in range(int(squarings.max(initial=0))):
        if squarings.min() > step:  # every matrix (no copies in and out)
            E = E @ E
        else:
            more = squarings > step
            E[more] = E[more] @ E[more]
    return E


def loop_indices(plant: StateSpaceMatrices, controller: Controller) -> tuple[list[int], list[int]]:
    """Columns of the driven plant inputs and rows of the plant outputs the controller reads."""
    for names, known, what in (
        (controller.outputs, plant.inputs, "input"),
        (controller.inputs, plant.outputs, "output"),
    ):
        unknown = [name for name in names if name not in known]
        if unknown:
            raise InputError(f"{controller.source}: the plant has no {what} {unknown[0]!r}: {', '.join(known)}")
    return [plant.inputs.index(n) for n in controller.outputs], [plant.outputs.index(n) for n in controller.inputs]


def close_arrays(
    A: np.ndarray,
    B: np.ndarray,
    C: np.ndarray,
    D: np.ndarray,
    controller: Controller,
    u_cols: Sequence[int],
    y_rows: Sequence[int],
    factors: ArrayLike | None = None,
    outputs: bool = True,
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None, np.ndarray | None]:
    """The closed-loop matrices of plant arrays (already discretized for a
    digital loop) and a controller without delay (see the module docstring).

    A (..., n, n), B (..., n, m), C (..., p, n), D (..., p, m); ``factors``
    (..., m_c) multiply the driven signals (real or complex; default 1).
    Returns (A_cl, B_cl, C_cl, D_cl) with states [x; x_c], inputs r (all m
    plant inputs), outputs [y; u at the driven inputs]; only A_cl (the others
    None) when ``outputs`` is False."""
    if controller.delay_samples:
        raise ValueError("close_arrays takes a controller without delay: use delayed()")
    Ac, Bc, Cc, Dc = controller.A, controller.B, controller.C, controller.D
    mc = Cc.shape[0]
    Bu = B[..., :, u_cols]
    Cy = C[..., y_rows, :]
    Dyu = D[..., y_rows, :][..., :, u_cols]
    f = np.ones(mc) if factors is None else np.asarray(factors)
    F = f[..., :, None]  # F @ X == diag(f) X
    product = F * (Dc @ Dyu)
    loop = np.eye(mc) - product
    try:
        M = np.linalg.inv(loop)
    except np.linalg.LinAlgError:
        M = None
    # singular to working precision too: ‖L⁻¹‖ (1 + ‖F D_c D‖) past the rounding of L's entries (found by
    # review: a gain of 1/D at a condition made 1 − D_c D 1e-16, and eig gave a pole at −1.7e18)
    if M is None or np.any(
        np.abs(M).max(axis=(-2, -1)) * (1.0 + np.abs(product).max(axis=(-2, -1))) * WELL_POSED_ROUNDINGS * mc * EPS
        >= 1.0
    ):
        raise IllPosedLoop(
            f"{controller.source}: the loop is not well posed: I - D_c D_plant is singular to working "
            "precision (the algebraic loop through the feed-throughs has no solution)"
        ) from None
    # v = Vx x + Vc x_c (+ Vr r)
    MF = M * np.swapaxes(F, -1, -2)  # M diag(f)
    Vx = MF @ (Dc @ Cy)
    Vc = MF @ Cc
    Acl = assemble([[A + Bu @ Vx, Bu @ Vc], [Bc @ (Cy + Dyu @ Vx), Ac + Bc @ Dyu @ Vc]])
    if not outputs:
        return Acl, None, None, None
    Dyr = D[..., y_rows, :]
    Vr = MF @ (Dc @ Dyr)
    E = np.zeros((mc, B.shape[-1]))
    E[np.arange(mc), u_cols] = 1.0
    Du = D[..., :, u_cols]
    Bcl = assemble([[B + Bu @ Vr], [Bc @ (Dyr + Dyu @ Vr)]])
    Ccl = assemble([[C + Du @ Vx, Du @ Vc], [Vx, Vc]])
    Dcl = assemble([[D + Du @ Vr], [E + Vr]])
    return Acl, Bcl, Ccl, Dcl


def assemble(blocks: Sequence[Sequence[np.ndarray]]) -> np.ndarray:
    """``np.block`` for batched matrices: the blocks' leading axes broadcast."""
    parts = [block for row in blocks for block in row]
    batch = np.broadcast_shapes(*(part.shape[:-2] for part in parts))
    heights = [row[0].shape[-2] for row in blocks]
    widths = [block.shape[-1] for block in blocks[0]]
    out = np.empty((*batch, sum(heights), sum(widths)), dtype=np.result_type(*parts))
    top = 0
    for row, height in zip(blocks, heights, strict=True):
        left = 0
        for block, width in zip(row, widths, strict=True):
            out[..., top : top + height, left : left + width] = block
            left += width
        top += height
    return out


def surface_states(model: Model) -> dict[str, tuple[str, str]]:
    """Surface → (deflection state, rate state) of the actuator model (rad, rad/s)."""
    found = {}
    for surface in model.surface_names:
        deflection, rate = f"delta_{surface}", f"delta_{surface}_dot"
        if deflection in model.state_names and rate in model.state_names:
            found[surface] = (deflection, rate)
    return found


def close_loop(
    model: Model,
    controller: Controller,
    q_psf: ArrayLike,
    velocity_fps: ArrayLike,
    reference_speed_fps: float | None = None,
    factors: ArrayLike | None = None,
) -> ClosedLoop:
    """The closed loop at q̄ (psf) and U (fps), batched like ``model.matrices``,
    with every plant state (see the module docstring)."""
    check_signals(controller, model)
    plant = model.matrices(q_psf, velocity_fps, reference_speed_fps)
    return close_plant(plant, controller, surface_states(model), factors)


def close_plant(
    plant: StateSpaceMatrices,
    controller: Controller,
    surfaces: dict[str, tuple[str, str]] | None = None,
    factors: ArrayLike | None = None,
) -> ClosedLoop:
    """``close_loop`` on given plant matrices; ``surfaces`` names the surface
    states to add as outputs (``surface_states``)."""
    u_cols, y_rows = loop_indices(plant, controller)
    A, B, C, D = plant.A, plant.B, plant.C, plant.D
    if controller.digital:
        A, B = zoh(A, B, controller.dt)
    K = delayed(controller)
    Acl, Bcl, Ccl, Dcl = close_arrays(A, B, C, D, K, u_cols, y_rows, factors)
    states = (*plant.states, *controller_state_names(controller))
    outputs = [*plant.outputs, *controller.outputs]
    units = dict(plant.output_units) | dict.fromkeys(controller.outputs, "rad")
    rows = []
    for deflection, rate in (surfaces or {}).values():
        rows += [plant.states.index(deflection), plant.states.index(rate)]
        outputs += [deflection, rate]
        units |= {deflection: "rad", rate: "rad/s"}
    if rows:
        pick = np.zeros((len(rows), Acl.shape[-1]))
        pick[np.arange(len(rows)), rows] = 1.0
        Ccl = assemble([[Ccl], [pick]])
        Dcl = assemble([[Dcl], [np.zeros((len(rows), Dcl.shape[-1]))]])
    return ClosedLoop(Acl, Bcl, Ccl, Dcl, states, tuple(plant.inputs), tuple(outputs), units, controller.dt)
