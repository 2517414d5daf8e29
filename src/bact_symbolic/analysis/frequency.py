"""Frequency responses from the surface commands to the outputs, per degree
of command: accelerometers in g/deg, pitch in deg/deg, plunge in ft/deg
(``signals.per_degree``).

``evaluate`` is the batched kernel: C (jωI − A)⁻¹ B + D for all frequencies
(and any leading batch axes of A, B, C, D) at once. By default it solves
block by block: the state graph of A (x_i depends on x_j where A_ij ≠ 0)
splits into strongly connected blocks that can be solved one after the
other (for the BACT model: each actuator, the turbulence filter, then the
wing), each block in closed form (one or two states) or through its
eigenvectors, vectorized over all frequencies.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from bact_symbolic.analysis.signals import checked_names, per_degree, surface_names
from bact_symbolic.errors import InputError
from bact_symbolic.model import Model, check_condition

#: Upper bound on the elements of one batched solve (complex), to bound memory.
_CHUNK_ELEMENTS = 4_000_000
METHODS = ("blocks", "schur", "solve")
#: A block's eigenvectors are used when their condition number is below this, else the block is LU-solved.
_EIGENVECTOR_CONDITION = 1e8


def evaluate(
    A: ArrayLike, B: ArrayLike, C: ArrayLike, D: ArrayLike | None, omega_rad_s: ArrayLike, method: str = "blocks"
) -> np.ndarray:
    """C (jωI − A)⁻¹ B + D at each ω (rad/s): complex (..., n_f, n_out, n_in).

    A (..., n, n), B (..., n, m), C (..., p, n), D (..., p, m) or None; their
    leading batch axes broadcast. All frequencies are solved together, never
    in a Python loop per frequency:

    - ``"blocks"`` (default): block-triangular solve (module docstring):
      blocks of one or two states in closed form (exact also for a double
      pole), larger ones through their eigenvectors where those are well
      conditioned, else by LU; a Python loop over the blocks only.
    - ``"schur"``: A = Z T Zᴴ (complex Schur, unitary, fine for
      defective A such as the turbulence filter's double pole), then
      (jωI − T) X = Zᴴ B by back substitution vectorized over ω, batch and
      inputs; a Python loop over the n states only.
    - ``"solve"``: one batched LU solve of (jωI − A) X = B per chunk of
      frequencies (a check on the first; about 5x slower for the 12-state model)."""
    omega = np.asarray(omega_rad_s, dtype=float)
    if omega.ndim != 1:
        raise InputError(f"omega_rad_s must be 1-D, got shape {omega.shape}")
    return evaluate_at(A, B, C, D, 1j * omega, method)


def evaluate_at(
    A: ArrayLike, B: ArrayLike, C: ArrayLike, D: ArrayLike | None, points: ArrayLike, method: str = "blocks"
) -> np.ndarray:
    """C (sI − A)⁻¹ B + D at complex ``points`` s: the Laplace variable, or z
    for a discrete-time system (z = e^{jωdt} on the unit circle). Shapes and
    methods as in ``evaluate``, which is this at s = jω."""
    A = np.asarray(A)
    B = np.asarray(B)
    C = np.asarray(C)
    n, m, p = A.shape[-1], B.shape[-1], C.shape[-2]
    if A.shape[-2] != n or B.shape[-2] != n or C.shape[-1] != n:
        raise InputError(f"inconsistent shapes A {A.shape}, B {B.shape}, C {C.shape}")
    D = np.zeros((p, m)) if D is None else np.asarray(D)
    if D.shape[-2:] != (p, m):
        raise InputError(f"D must end in ({p}, {m}), got {D.shape}")
    s = np.asarray(points, dtype=complex)
    if s.ndim != 1:
        raise InputError(f"points must be 1-D, got shape {s.shape}")
    if method not in METHODS:
        raise InputError(f"unknown method {method!r}: choose from {', '.join(METHODS)}")
    batch = np.broadcast_shapes(A.shape[:-2], B.shape[:-2], C.shape[:-2], D.shape[:-2])
    A = np.broadcast_to(A, (*batch, n, n))
    B = np.broadcast_to(B, (*batch, n, m))
    C = np.broadcast_to(C, (*batch, p, n))
    D = np.broadcast_to(D, (*batch, p, m))
    if method == "blocks":
        with _one_blas_thread():
            return _evaluate_blocks(A, B, C, D, s)
    if method == "schur":
        return _evaluate_schur(A, B, C, D, s)
    return _evaluate_solve(A, B, C, D, s)


_CONTROLLER = []


def _one_blas_thread():
    """One BLAS thread for the thin products of the block solve: a threaded
    BLAS only stalls on them on a busy machine (about 2 µs to switch)."""
    if not _CONTROLLER:
        from threadpoolctl import ThreadpoolController

        _CONTROLLER.append(ThreadpoolController())
    return _CONTROLLER[0].limit(limits=1, user_api="blas")


def triangular_blocks(pattern: np.ndarray) -> list[np.ndarray]:
    """The strongly connected components of the graph i → j where
    ``pattern[i, j]`` (state i depends on state j), in an order in which each
    block depends only on blocks before it (Tarjan's algorithm)."""
    key = (pattern.shape[0], np.packbits(pattern).tobytes())
    if key in _BLOCKS:
        return _BLOCKS[key]
    n = pattern.shape[0]
    successors = [np.flatnonzero(pattern[i]).tolist() for i in range(n)]
    index, low, on_stack, stack, blocks = [-1] * n, [0] * n, [False] * n, [], []
    counter = 0
    for root in range(n):
        if index[root] >= 0:
            continue
        work = [(root, 0)]
        while work:
            node, edge = work.pop()
            if edge == 0:
                index[node] = low[node] = counter
                counter += 1
                stack.append(node)
                on_stack[node] = True
            if edge < len(successors[node]):
                work.append((node, edge + 1))
                child = successors[node][edge]
                if index[child] < 0:
                    work.append((child, 0))
                elif on_stack[child]:
                    low[node] = min(low[node], index[child])
                continue
            if low[node] == index[node]:
                block = []
                while True:
                    member = stack.pop()
                    on_stack[member] = False
                    block.append(member)
                    if member == node:
                        break
                blocks.append(np.array(sorted(block)))
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[node])
    _remember(key, blocks)
    return blocks


_BLOCKS: dict = {}


def _remember(key, value) -> None:
    """Keep the block structures of the last few sparsity patterns (a model has one or two)."""
    if len(_BLOCKS) > 64:
        _BLOCKS.clear()
    _BLOCKS[key] = value


def _evaluate_blocks(A, B, C, D, s):
    batch, n, m, f = A.shape[:-2], A.shape[-1], B.shape[-1], s.size
    p = C.shape[-2]
    pattern = np.any(A.reshape(-1, n, n) != 0, axis=0)
    feeds = np.any(B.reshape(-1, n, m) != 0, axis=0)
    observed = np.any(C.reshape(-1, p, n) != 0, axis=(0, 1))
    X = np.zeros((*batch, n, m, f), dtype=complex)  # state i, input j, at every ω
    for block, inputs, live in _solve_plan(pattern, feeds, observed):
        rhs = np.empty((*batch, block.size, live.size, f), dtype=complex)
        rhs[...] = B[..., block[:, None], live][..., None]
        if inputs.size:
            rhs += _real_times(A[..., block[:, None], inputs], X[..., inputs[:, None], live, :])
        X[..., block[:, None], live, :] = _solve_block(A[..., block[:, None], block], s, rhs)
    Y = np.moveaxis(_real_times(C, X), -1, -3)  # (..., f, p, m)
    Y += D[..., None, :, :]
    return Y


def _solve_plan(pattern: np.ndarray, feeds: np.ndarray, observed: np.ndarray):
    """The blocks of ``triangular_blocks`` that reach an output, each with the
    earlier states it depends on and the inputs that reach it (the others
    are zero there and are not computed)."""
    key = (*(np.packbits(x).tobytes() for x in (pattern, feeds, observed)), pattern.shape, feeds.shape)
    if key in _BLOCKS:
        return _BLOCKS[key]
    blocks = triangular_blocks(pattern)
    state_block = np.empty(pattern.shape[0], dtype=int)
    for k, block in enumerate(blocks):
        state_block[block] = k
    reach = [feeds[block].any(axis=0) for block in blocks]
    for k, block in enumerate(blocks):
        for j in set(state_block[np.flatnonzero(pattern[block].any(axis=0))].tolist()) - {k}:
            reach[k] = reach[k] | reach[j]
    needed = [bool(observed[block].any()) for block in blocks]
    for k in range(len(blocks) - 1, -1, -1):
        dependents = [i for i in range(k + 1, len(blocks)) if pattern[np.ix_(blocks[i], blocks[k])].any()]
        needed[k] = needed[k] or any(needed[i] for i in dependents)
    plan, solved = [], []
    for k, block in enumerate(blocks):
        live = np.flatnonzero(reach[k])
        if needed[k] and live.size:
            inputs = np.array([j for j in solved if pattern[block, j].any()], dtype=int)
            plan.append((block, inputs, live))
        solved += block.tolist()
    _remember(key, plan)
    return plan


def _real_times(M, X):
    """M (..., p, k) real times X (..., k, a, b) complex, as one real product on the interleaved parts."""
    shape = X.shape
    flat = np.ascontiguousarray(X).reshape(*shape[:-2], -1).view(float)  # (..., k, 2 a b)
    product = np.ascontiguousarray(M, dtype=float) @ flat
    return product.view(complex).reshape(*product.shape[:-1], *shape[-2:])


def _complex_times(M, X):
    """M (..., p, k) complex times X (..., k, a, b) complex, as two real products."""
    product = _real_times(M.real, X)
    product += 1j * _real_times(M.imag, X)
    return product


def _solve_block(A, s, rhs):
    """(sI − A)⁻¹ rhs for a block A (..., b, b), s (f,), rhs (..., b, m, f)."""
    b = A.shape[-1]
    if b == 1:
        return rhs / (s - A[..., 0, 0, None, None, None])
    if b == 2:
        a00, a01, a10, a11 = (A[..., i, j, None, None] for i, j in ((0, 0), (0, 1), (1, 0), (1, 1)))
        d0, d1 = s - a00, s - a11
        det = d0 * d1 - a01 * a10
        r0, r1 = rhs[..., 0, :, :], rhs[..., 1, :, :]
        return np.stack([(d1 * r0 + a01 * r1) / det, (a10 * r0 + d0 * r1) / det], axis=-3)
    values, vectors = np.linalg.eig(A)
    try:
        inverse = np.linalg.inv(vectors)
        condition = np.abs(vectors).max(axis=(-2, -1)) * np.abs(inverse).max(axis=(-2, -1)) * b
    except np.linalg.LinAlgError:
        condition = np.inf
    if np.all(condition < _EIGENVECTOR_CONDITION):
        modal = _complex_times(inverse, rhs)
        modal /= s - values[..., None, None]
        return _complex_times(vectors, modal)
    resolvent = s[:, None, None] * np.eye(b) - A[..., None, :, :]  # (..., f, b, b)
    solution = np.linalg.solve(resolvent, np.moveaxis(rhs, -1, -3))  # (..., f, b, m)
    return np.moveaxis(solution, -3, -1)


def _evaluate_schur(A, B, C, D, s):
    from scipy.linalg import schur

    batch, n, m, p, f = A.shape[:-2], A.shape[-1], B.shape[-1], C.shape[-2], s.size
    flat = A.reshape(-1, n, n)
    T = np.empty(flat.shape, dtype=complex)
    Z = np.empty(flat.shape, dtype=complex)
    for k, matrix in enumerate(flat):  # one small Schur per batch item
        T[k], Z[k] = schur(matrix, output="complex")
    T, Z = T.reshape(*batch, n, n), Z.reshape(*batch, n, n)
    Bt = np.swapaxes(Z, -1, -2).conj() @ B  # (..., n, m)
    Ct = C @ Z  # (..., p, n)
    X = np.empty((*batch, n, f * m), dtype=complex)  # row i: X_i at every (ω, input)
    for i in range(n - 1, -1, -1):
        rhs = np.broadcast_to(Bt[..., i, None, :], (*batch, f, m)).reshape(*batch, f * m)
        if i < n - 1:
            # einsum, not matmul: these thin products are faster in numpy's own
            # loop than in a threaded BLAS, which stalls on a busy machine
            rhs = rhs + np.einsum("...k,...kj->...j", T[..., i, i + 1 :], X[..., i + 1 :, :])
        pivot = np.repeat(s - T[..., i, i, None], m, axis=-1)  # (..., f*m)
        X[..., i, :] = rhs / pivot
    Y = np.einsum("...pn,...nj->...pj", Ct, X).reshape(*batch, p, f, m)
    return np.moveaxis(Y, -3, -2) + D[..., None, :, :]


def _evaluate_solve(A, B, C, D, s):
    batch, n, m, p = A.shape[:-2], A.shape[-1], B.shape[-1], C.shape[-2]
    A, B, C, D = (x[..., None, :, :] for x in (A, B, C, D))
    identity = np.eye(n)
    result = np.empty((*batch, s.size, p, m), dtype=complex)
    chunk = max(1, _CHUNK_ELEMENTS // max(1, int(np.prod(batch, dtype=int)) * n * (n + m)))
    for start in range(0, s.size, chunk):
        w = s[start : start + chunk]
        resolvent = w[:, None, None] * identity - A
        X = np.linalg.solve(resolvent, np.broadcast_to(B, (*resolvent.shape[:-1], m)))
        result[..., start : start + chunk, :, :] = C @ X + D
    return result


def rounding_floor(A: ArrayLike, B: ArrayLike, C: ArrayLike, D: ArrayLike, points: ArrayLike) -> np.ndarray:
    """The size of the rounding in C (sI − A)⁻¹ B + D at each complex point s, real
    (n_f, p, m): 16 n eps (|C| |X| + |D|), X = (sI − A)⁻¹ B, n the states (16 times
    the rounding bound n eps of the sums that form each entry). A response not above
    it is zero to working precision: its terms cancel, and the computed value is
    their rounding (an accelerometer at 0 Hz: a static deflection has no acceleration).
    A (n, n) and the others of one system; a singular sI − A gives inf there."""
    A, B, C, D = (np.asarray(x) for x in (A, B, C, D))
    n, m = A.shape[-1], B.shape[-1]
    s = np.asarray(points, dtype=complex).reshape(-1)
    floor = np.empty((s.size, C.shape[-2], m))
    chunk = max(1, _CHUNK_ELEMENTS // (n * (n + m)))
    for start in range(0, s.size, chunk):
        w = s[start : start + chunk]
        resolvent = w[:, None, None] * np.eye(n) - A
        try:
            X = np.linalg.solve(resolvent, np.broadcast_to(B, (w.size, n, m)))
        except np.linalg.LinAlgError:  # (one point on a pole: each on its own)
            X = np.stack([_solved_or_inf(r, B) for r in resolvent])
        floor[start : start + chunk] = np.abs(C) @ np.abs(X) + np.abs(D)
    return 16 * n * np.finfo(float).eps * floor


def _solved_or_inf(resolvent: np.ndarray, B: np.ndarray) -> np.ndarray:
    try:
        return np.linalg.solve(resolvent, B)
    except np.linalg.LinAlgError:
        return np.full(B.shape, np.inf)


@dataclass(frozen=True)
class FrequencyResponse:
    """Response per degree of command at one condition.

    ``response`` is complex (n_f, n_outputs, n_inputs); ``units`` gives each
    output's unit per degree (g/deg, deg/deg, ft/deg); ``rounding`` (where
    asked for: ``rounding_floor`` in the same units, else None) the size of
    each entry's rounding."""

    frequency_hz: np.ndarray
    response: np.ndarray
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    units: dict[str, str]
    q_psf: float
    velocity_fps: float
    rounding: np.ndarray | None = None
    followed_phase: np.ndarray | None = None  # (deg) where asked for: ``followed_phase_deg``
    #: The inputs' and outputs' abbreviations for legends (``Model.short_name``; else upper case).
    short_names: dict[str, str] = field(default_factory=dict)

    def short_name(self, name: str) -> str:
        return self.short_names.get(name, name.upper())

    @property
    def magnitude(self) -> np.ndarray:
        """|response|, in ``units``."""
        return np.abs(self.response)

    @property
    def phase_deg(self) -> np.ndarray:
        """Phase in deg, unwrapped along frequency (followed between the
        frequencies where it was asked for: ``followed_phase_deg``; else
        unwrapped on the grid as it is). Where the response is zero (an
        accelerometer at 0 Hz, a channel without effect) the phase is undefined
        (``phase_defined``) and takes the value of the nearest frequency where
        it is defined (0 for a channel that is zero everywhere)."""
        if self.followed_phase is not None:
            return self.followed_phase
        return unwrapped_phase_deg(self.response, rounding=self.rounding)

    @property
    def phase_defined(self) -> np.ndarray:
        """Where the phase is defined (boolean, as ``response``): see ``phase_defined``."""
        return phase_defined(self.response, rounding=self.rounding)


def phase_defined(response: np.ndarray, axis: int = 0, rounding: np.ndarray | None = None) -> np.ndarray:
    """Where the phase of a response is defined: the response above its rounding
    (``rounding_floor``, where given: not a zero to working precision, such as an
    accelerometer's at 0 Hz, whatever the grid), else above 1e-12 of its largest
    magnitude along ``axis``."""
    magnitude = np.abs(np.asarray(response, dtype=complex))
    if rounding is not None:
        # (found by review: 1e-12 of the largest on a grid below the resonance, 0 to 0.05 Hz, let
        # the rounding at 0 Hz through as a phase)
        return magnitude > rounding
    return magnitude > 1e-12 * magnitude.max(axis=axis, keepdims=True)


def unwrapped_phase_deg(
    response: np.ndarray, axis: int = 0, rounding: np.ndarray | None = None, defined: np.ndarray | None = None
) -> np.ndarray:
    """Unwrapped phase (deg) along ``axis``, zeros bridged by their nearest defined neighbour
    (``defined``: where the phase is, default ``phase_defined``)."""
    values = np.moveaxis(np.asarray(response, dtype=complex), axis, 0)
    if defined is None:
        defined = phase_defined(response, axis, rounding)
    defined = np.moveaxis(defined, axis, 0)
    index = np.arange(values.shape[0]).reshape((-1,) + (1,) * (values.ndim - 1))
    # nearest defined sample: the next one after, else the last one before
    after = np.where(defined, index, values.shape[0])
    after = np.flip(np.minimum.accumulate(np.flip(after, 0), axis=0), 0)
    before = np.maximum.accumulate(np.where(defined, index, -1), axis=0)
    source = np.where(after < values.shape[0], after, before)
    angle = np.angle(values)
    filled = np.where(source >= 0, np.take_along_axis(angle, np.clip(source, 0, None), axis=0), 0.0)
    return np.moveaxis(np.degrees(np.unwrap(filled, axis=0)), 0, axis)


#: The phase is followed between frequencies where the response turns by at most this (rad); wider turns are halved.
PHASE_STEP_RAD = np.pi / 4
#: Halvings of one interval at most (a zero on the axis turns the phase by 180 deg at once: no halving follows it).
PHASE_HALVINGS = 40
#: The phase is followed on this many frequencies across the asked range besides the asked ones: a whole turn
#: between two neighbours looks like none, so the neighbours must be near enough for one feature at a time.
PHASE_BASE_POINTS = 2049
#: The phase is followed on at most this many frequencies in all (found by review: a response of
#: rounding alone turned by more than 45 deg between most neighbours at every halving, 1.5 M of them).
PHASE_MOST_POINTS = 65536


def followed_phase_deg(
    frequency_hz: np.ndarray,
    response: np.ndarray,
    defined: np.ndarray,
    respond: Callable[[np.ndarray], np.ndarray],
) -> np.ndarray:
    """The phase (deg) of ``response`` (n_f, ...) at ``frequency_hz`` (Hz),
    continuous in frequency from its principal value at the lowest
    frequency, followed on the asked frequencies and ``PHASE_BASE_POINTS``
    more across their range (``respond(f)``, (k,) Hz → (k, ...), gives the
    response there): where it turns by more than ``PHASE_STEP_RAD`` between
    two neighbouring frequencies (both defined), at their midpoint as well,
    and so on. The phase at a frequency so does not depend on the grid it is
    asked on (found by review: with 3 points from 0 to 60 Hz, TEI due to TE
    at 60 Hz came out a turn from its value on 4001), unless two features
    turning it the same way lie within one base step. Undefined points
    (``defined`` False) as ``unwrapped_phase_deg``."""
    given = np.argsort(np.asarray(frequency_hz, dtype=float), kind="stable")  # (followed in increasing order)
    f = np.asarray(frequency_hz, dtype=float)[given]
    values = np.asarray(response, dtype=complex)[given]
    defined = np.asarray(defined, dtype=bool)[given]
    asked = np.ones(f.size, dtype=bool)
    floor = None  # an added point's phase is defined above 1e-12 of the channel's largest asked magnitude

    def merge(more: np.ndarray) -> None:
        nonlocal f, values, defined, asked, floor
        extra = np.asarray(respond(more), dtype=complex)
        if floor is None:
            floor = 1e-12 * np.abs(np.concatenate([values, extra])).max(axis=0)
        order = np.argsort(np.concatenate([f, more]), kind="stable")
        f = np.concatenate([f, more])[order]
        values = np.concatenate([values, extra])[order]
        defined = np.concatenate([defined, np.abs(extra) > floor])[order]
        asked = np.concatenate([asked, np.zeros(more.size, dtype=bool)])[order]

    if f.size > 1 and f[-1] > f[0]:
        merge(np.linspace(f[0], f[-1], PHASE_BASE_POINTS)[1:-1])
    for _ in range(PHASE_HALVINGS):
        if f.size < 2:
            break
        turn = np.abs(np.angle(values[1:] * np.conj(values[:-1])))
        wide = ((turn > PHASE_STEP_RAD) & defined[1:] & defined[:-1]).reshape(f.size - 1, -1).any(axis=1)
        if not wide.any() or f.size + np.count_nonzero(wide) > PHASE_MOST_POINTS:
            break  # (a response of rounding alone turns at random everywhere)
        merge(0.5 * (f[:-1] + f[1:])[wide])
    phase = np.empty(values[asked].shape)
    phase[given] = unwrapped_phase_deg(values, defined=defined)[asked]
    return phase


def check_frequencies(frequency_hz: ArrayLike) -> np.ndarray:
    """A 1-D array of finite frequencies ≥ 0 (Hz); else InputError."""
    f = check_condition("frequency_hz", frequency_hz, allow_zero=True)
    f = np.atleast_1d(f)
    if f.ndim != 1:
        raise InputError(f"frequency_hz must be 1-D, got shape {f.shape}")
    return f


def frequency_response(
    model: Model,
    q_psf: float,
    velocity_fps: float,
    frequency_hz: ArrayLike,
    inputs: str | Iterable[str] | None = None,
    outputs: str | Iterable[str] | None = None,
    rounding: bool = False,
    follow_phase: bool = False,
) -> FrequencyResponse:
    """Frequency response at q̄ (psf) and U (fps) from surface commands
    (the model's surface names; default all) to outputs (default all), per
    degree of command, at ``frequency_hz`` (Hz); with ``rounding``, the size
    of each entry's rounding too (``rounding_floor``: one more solve a frequency);
    with ``follow_phase``, the phase followed between the frequencies
    (``followed_phase_deg``: more solves where it turns fast)."""
    f = check_frequencies(frequency_hz)
    chosen_inputs = surface_names(model, inputs)
    chosen_outputs = checked_names(outputs, model.output_names, "output")
    m = model.matrices(q_psf, velocity_fps)
    if m.A.ndim != 2:
        raise InputError("frequency_response takes one condition (scalar q_psf and velocity_fps)")
    columns = [m.inputs.index(model.command_input(name)) for name in chosen_inputs]
    rows = [m.outputs.index(name) for name in chosen_outputs]
    system = (m.A, m.B[:, columns], m.C[rows], m.D[np.ix_(rows, columns)])
    G = evaluate(*system, 2 * np.pi * f)
    units = {name: per_degree(m.output_units[name]) for name in chosen_outputs}
    factors = np.array([units[name][1] for name in chosen_outputs])[:, None]
    response = G * factors
    floor = rounding_floor(*system, 2j * np.pi * f) * factors if rounding else None
    followed = None
    if follow_phase:
        followed = followed_phase_deg(
            f,
            response,
            phase_defined(response, rounding=floor),
            lambda more: evaluate(*system, 2 * np.pi * more) * factors,
        )
    return FrequencyResponse(
        frequency_hz=f,
        response=response,
        inputs=chosen_inputs,
        outputs=chosen_outputs,
        units={name: unit for name, (unit, _) in units.items()},
        q_psf=float(q_psf),
        velocity_fps=float(velocity_fps),
        rounding=floor,
        followed_phase=followed,
        short_names={name: model.short_name(name) for name in (*chosen_inputs, *chosen_outputs)},
    )


@dataclass(frozen=True)
class Peak:
    """A local maximum of a magnitude response."""

    frequency_hz: float
    magnitude: float


def response_peaks(
    model: Model,
    q_psf: float,
    velocity_fps: float,
    input: str,
    output: str,
    f_min_hz: float = 0.0,
    f_max_hz: float = 12.0,
    points: int = 2401,
    rtol: float = 1e-8,
) -> list[Peak]:
    """Local maxima of |response| (per degree of command) in [f_min, f_max] Hz,
    found on a grid of ``points`` and refined by bounded maximization; by
    frequency."""
    from scipy.optimize import minimize_scalar

    if not 0 <= f_min_hz < f_max_hz:
        raise InputError(f"need 0 <= f_min_hz < f_max_hz, got {f_min_hz!r}, {f_max_hz!r}")
    grid = np.linspace(f_min_hz, f_max_hz, int(points))

    def magnitude(f):
        return np.abs(frequency_response(model, q_psf, velocity_fps, f, input, output).response[:, 0, 0])

    values = magnitude(grid)
    peaks = []
    for j in range(1, grid.size - 1):
        if values[j] > values[j - 1] and values[j] >= values[j + 1]:
            best = minimize_scalar(
                lambda f: -magnitude(np.array([f]))[0],
                bounds=(grid[j - 1], grid[j + 1]),
                method="bounded",
                options={"xatol": rtol * grid[j]},
            )
            peaks.append(Peak(float(best.x), float(-best.fun)))
    return peaks
