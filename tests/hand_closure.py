"""A closed loop by hand, written separately from ``bact_symbolic.controller``:
the hand-coded plant of ``hand_reference.state_space`` and a controller
joined as one block-diagonal system whose inputs are wired to its outputs
(a static interconnection, the linear-fractional form), discretized with
``scipy.signal.cont2discrete`` and delayed by a separate delay-line system
for a digital controller. Convention u = K y, no implied minus sign."""

import numpy as np
from scipy.linalg import block_diag
from scipy.optimize import brentq
from scipy.signal import cont2discrete

import hand_reference

INPUTS = ("te_cmd", "us_cmd", "ls_cmd", "eta")
OUTPUTS = ("lei", "leo", "tei", "teo", "pitch", "plunge")


def plant(p, q_psf, velocity_fps, dt=0.0):
    """The hand-coded plant (A, B, C, D), zero-order-hold discretized when dt > 0."""
    A, B, C, D = hand_reference.state_space(p, q_psf, velocity_fps)
    if dt > 0:
        A, B, C, D, _ = cont2discrete((A, B, C, D), dt, method="zoh")
    return A, B, C, D


def closed_loop_matrix(p, q_psf, velocity_fps, K, factors=None):
    """The closed loop's state matrix (continuous, or the transition matrix of
    a digital loop) for a controller ``K`` (fields inputs, outputs, A, B, C,
    D, dt, delay_samples); ``factors`` multiply the commands it sends."""
    dt = K.dt
    A, B, C, D = plant(p, q_psf, velocity_fps, dt)
    u = [INPUTS.index(name) for name in K.outputs]
    y = [OUTPUTS.index(name) for name in K.inputs]
    m, r = len(u), len(y)
    f = np.ones(m) if factors is None else np.asarray(factors)
    delay = K.delay_samples
    # blocks: plant (in u, out y_c), controller (in y_c, out v), delay line (in v, out v delayed)
    blocks = [(A, B[:, u], C[y], D[np.ix_(y, u)]), (K.A, K.B, K.C, K.D)]
    if delay:
        shift = np.eye(delay * m, k=-m)  # z_1 <- input, z_i <- z_(i-1)
        into = np.zeros((delay * m, m))
        into[:m] = np.eye(m)
        out = np.zeros((m, delay * m))
        out[:, -m:] = np.eye(m)
        blocks.append((shift, into, out, np.zeros((m, m))))
    Ag = block_diag(*(b[0] for b in blocks))
    Bg = block_diag(*(b[1] for b in blocks))
    Cg = block_diag(*(b[2] for b in blocks))
    Dg = block_diag(*(b[3] for b in blocks))
    # inputs (u, y_c[, delay in]) from outputs (y_c, v[, v delayed])
    N = np.zeros((Bg.shape[1], Cg.shape[0]), dtype=complex)
    last = r + m if not delay else r + 2 * m
    N[:m, last - m : last] = np.diag(f)  # u = f * (newest or delayed command)
    N[m : m + r, :r] = np.eye(r)  # the controller reads y_c
    if delay:
        N[m + r :, r : r + m] = np.eye(m)  # the delay line takes the controller's command
    closed = Ag + Bg @ N @ np.linalg.solve(np.eye(Dg.shape[0]) - Dg @ N, Cg)
    return closed if factors is not None and np.iscomplexobj(factors) else closed.real


def growth(p, q_psf, velocity_fps, K, factors=None) -> float:
    """Largest growth rate (1/s): max Re s, or max ln|z| / dt for a digital loop."""
    values = np.linalg.eigvals(closed_loop_matrix(p, q_psf, velocity_fps, K, factors))
    if K.dt > 0:
        with np.errstate(divide="ignore"):  # a pole at z = 0 (a delay nothing feeds back into) decays at once
            return float(np.log(np.abs(values)).max() / K.dt)
    return float(values.real.max())


def stable(p, q_psf, velocity_fps, K, factors=None) -> bool:
    return growth(p, q_psf, velocity_fps, K, factors) < 0


def flutter(p, velocity_fps, K, q_max=300.0, step=1.0):
    """The lowest q̄ (psf) at which the hand closed loop is unstable (scan, then
    Brent to 1e-12), and the frequency (Hz) of its unstable pole."""
    q = np.arange(0.0, q_max + step, step)
    g = np.array([growth(p, x, velocity_fps, K) for x in q])
    k = int(np.argmax(g > 0))
    assert k > 0 and g[k] > 0, "no crossing in the range"
    root = brentq(lambda x: growth(p, x, velocity_fps, K), q[k - 1], q[k], xtol=1e-12, rtol=1e-14)
    values = np.linalg.eigvals(closed_loop_matrix(p, root, velocity_fps, K))
    if K.dt > 0:
        values = np.log(values.astype(complex)) / K.dt
    critical = values[np.argmax(values.real)]
    return root, abs(critical.imag) / (2 * np.pi)
