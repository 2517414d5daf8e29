"""A short tour of the generated model: `python -m bact_symbolic.example`.

Prints the in-vacuo modes, the flutter onset at 400 fps and the Table 6
static pitch angles next to the paper's."""

from __future__ import annotations

import numpy as np

import bact_symbolic


def main() -> None:
    model = bact_symbolic.load_model()
    eig = np.linalg.eigvals(model.first_order(0.0, 400.0)["A"])
    print("in-vacuo modes (q = 0):")
    for value in sorted(eig[eig.imag > 0], key=lambda v: v.imag):
        print(f"  {abs(value) / (2 * np.pi):6.3f} Hz, damping ratio {-value.real / abs(value):.4f}")
    q = np.linspace(100.0, 200.0, 2001)
    growth = np.linalg.eigvals(model.first_order(q, 400.0)["A"]).real.max(axis=-1)
    onset = q[np.argmax(growth > 0)]
    print(f"flutter onset at 400 fps: about {onset:.1f} psf (paper: 150.8 psf)")
    print("Table 6 static pitch, theta_T + theta_0 (deg): ours vs the paper's model")
    for q_psf, theta_t, te, us, paper in [
        (112, 1.6, 0, 0, 2.17), (115, 1.6, 0, -10, 2.05), (126, 1.6, 0, 0, 2.28),
        (126, 1.6, 10, 0, 2.20), (120, 1.4, 0, 0, 1.95), (120, 4.5, 0, 0, 6.27),
    ]:  # fmt: skip
        theta0 = model.equilibrium(q_psf, np.radians(theta_t), np.radians([te, us, 0.0]))[1]
        pitch = theta_t + np.degrees(theta0)
        print(f"  q={q_psf:3d} psf theta_T={theta_t} TE={te:3d} US={us:4d}: {pitch:.3f} vs {paper}")


if __name__ == "__main__":
    main()
