"""The 1% thresholds of the ``strong-gradient`` validity check.

Deterministic quadrature of the exact f2 (37) and the linear f2 (38)
(``granmc.integrals.quadrature.reference``), nu = 0.3, e = 0.8, alpha = 1, T = 1:

1. for four velocity-gradient shapes L = s L0 / ||L0||_F, the largest relative
   departure of P_ii and gamma, and the s where it first reaches 1%
   (log-log interpolation);
2. with shear G and a temperature gradient tau along z, the relative departure
   |q_37 - q_38| / |q_37| for several tau;
3. the temperature gradient alone.

Usage: python benchmarks/validity_thresholds.py
"""
from __future__ import annotations

import numpy as np

import granmc as g
from granmc.integrals.quadrature import reference

SHAPES = {
    "simple shear": np.array([[0, 0, 1.0], [0, 0, 0], [0, 0, 0]]),
    "planar extension": np.diag([1.0, -1.0, 0.0]),
    "pure dilatation": np.eye(3),
    "axisymmetric extension": np.diag([1.0, -0.5, -0.5]),
}


def departure(st):
    ex, li = reference(st, f2="exact"), reference(st, f2="linear")
    dP = np.max(np.abs(np.diag(ex.P) - np.diag(li.P)) / np.abs(np.diag(ex.P)))
    dg = abs(ex.gamma - li.gamma) / abs(ex.gamma)
    dq = np.linalg.norm(ex.q - li.q) / np.linalg.norm(ex.q) if np.any(ex.q) else 0.0
    return max(dP, dg), dq


def main():
    s_grid = np.array([0.05, 0.1, 0.14, 0.2, 0.25, 0.3, 0.35, 0.4, 0.5])
    print("| shape | " + " | ".join(f"s={s:g}" for s in s_grid) + " | 1% at s |")
    print("|---|" + "---|" * (len(s_grid) + 1))
    for name, L0 in SHAPES.items():
        L0 = L0 / np.linalg.norm(L0)
        d = np.array([departure(g.FlowState(nu=0.3, e=0.8, grad_u=s * L0))[0] for s in s_grid])
        i = int(np.argmax(d >= 0.01))
        s1 = np.exp(np.interp(np.log(0.01), np.log(d[i - 1:i + 1]), np.log(s_grid[i - 1:i + 1])))
        print(f"| {name} | " + " | ".join(f"{x:.2%}" for x in d) + f" | {s1:.3f} |")
    print()
    print("| sigma G / T^(1/2) | " + " | ".join(f"tau={t:g}" for t in (0.01, 0.5, 1.9)) + " |")
    print("|---|---|---|---|")
    for G in (0.01, 0.0345, 0.1, 0.2):
        row = [departure(g.FlowState(nu=0.3, e=0.8, grad_u=[[0, 0, G], [0, 0, 0], [0, 0, 0]],
                                     grad_T=[0, 0, t]))[1] for t in (0.01, 0.5, 1.9)]
        print(f"| {G:g} | " + " | ".join(f"{x:.3%}" for x in row) + " |")
    print()
    for t in (0.1, 1.0, 1.9):
        dP, dq = departure(g.FlowState(nu=0.3, e=0.8, grad_T=[0, 0, t]))
        print(f"grad T alone, tau = {t:g}: P/gamma departure {dP:.1e}, q departure {dq:.1e}")


if __name__ == "__main__":
    main()
