"""
Monte Carlo against the closed form: P_xz over the solid fraction
=================================================================

The shear stress P_xz of simple shear, by Monte Carlo (:func:`granmc.estimate`,
error bars of two standard errors) and by the closed form (41)
(:func:`granmc.closed_form`), over the solid fraction nu, at e = 0.9,
alpha = 1, T = 1 and shear rate 0.2.
"""
import matplotlib.pyplot as plt
import numpy as np

import granmc
from granmc.flow.plotting import show_or_save

nus = np.linspace(0.05, 0.5, 10)
mc, se, cf = [], [], []
for nu in nus:
    state = granmc.FlowState.simple_shear(nu, 0.9, alpha=1.0, T=1.0, G=0.2)
    est = granmc.estimate(state, samples=20_000, seed=1, outputs=["P_xz"])
    mc.append(est.P[0, 2])
    se.append(est.P_stderr[0, 2])
    cf.append(granmc.closed_form(state).P[0, 2])

fine = np.linspace(0.02, 0.52, 200)
line = [granmc.closed_form(granmc.FlowState.simple_shear(nu, 0.9, alpha=1.0, T=1.0, G=0.2)).P[0, 2]
        for nu in fine]

fig, ax = plt.subplots(figsize=(6, 4))
ax.plot(fine, line, color="k", lw=1.2, label="closed form (41)")
ax.errorbar(nus, mc, yerr=2 * np.array(se), fmt="o", ms=4, capsize=3,
            label="Monte Carlo, 20 000 samples (±2 SE)")
ax.set_xlabel("solid fraction ν")
ax.set_ylabel("collisional shear stress $P_{xz}$ (m = σ = 1)")
ax.set_title("e = 0.9, α = 1, T = 1, shear rate 0.2")
ax.legend()
ax.grid(alpha=0.3)
fig.tight_layout()

z = (np.array(mc) - np.array(cf)) / np.array(se)
print("largest |MC - closed form| / SE:", f"{np.max(np.abs(z)):.2f}")

# as a script: a window, or pxz_over_nu.png where no window can open
show_or_save(fig, "pxz_over_nu.png")
