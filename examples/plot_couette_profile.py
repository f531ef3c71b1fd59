"""
A Couette profile: velocity, temperature and solid fraction
===========================================================

The gravity-free plane Couette flow of section 7 (eqs 57-61), solved by
:func:`granmc.solve_couette` with the closed-form closure of Jenkins & Savage
(:class:`granmc.ClosedFormClosure`), at e = 0.9, alpha = 1: plates at
z = ±L/2 = ±5 moving at ±U = ±1, wall energy flux Q = 0.001, pressure N = 0.05
(the case of ``scenes/couette_lambda_positive.toml``).  The result's validity
report says ``dilute`` (the streaming stress this collisional closure neglects
is large at nu ~ 0.3) and ``strong-gradient``: a picture of the solver, not of
a flow the closed forms describe well (see the warnings printed below).
"""
import matplotlib.pyplot as plt

import granmc
from granmc.flow.plotting import PROFILE_LABELS, show_or_save

e, alpha, L, U, Q, N = 0.9, 1.0, 10.0, 1.0, 0.001, 0.05
closure = granmc.ClosedFormClosure(e, alpha)
r = granmc.solve_couette(closure, L=L, U=U, Q=Q, N=N, points=201)

fig, axes = plt.subplots(1, 3, figsize=(10, 4), sharey=True)
for ax, values, key in zip(axes, (r.u, r.T, r.nu), ("u", "T", "nu")):
    ax.plot(values, r.z, lw=1.6)
    ax.set_xlabel(PROFILE_LABELS[key])
    ax.grid(alpha=0.3)
axes[0].set_ylabel(PROFILE_LABELS["z"])
fig.suptitle(f"plane Couette flow, J&S83 closed forms, e = {e:g}, α = {alpha:g}: plates at "
             f"z = ±{L / 2:g} moving at ±{U:g}, Q = {Q:g}, N = {N:g}\n"
             f"S/N = {r.S_over_N:.4f}, λ = {r.lam:.3f} (reduced units m = σ = 1)", fontsize=10)
fig.tight_layout()
print(f"S/N = {r.S_over_N:.4f}, nu from {r.nu.min():.3f} to {r.nu.max():.3f}")
print("warnings:", [w.code for w in r.warnings])

# as a script: a window, or couette_profile.png where no window can open
show_or_save(fig, "couette_profile.png")
