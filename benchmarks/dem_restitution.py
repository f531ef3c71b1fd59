"""Measured restitution of a binary head-on collision in LAMMPS against the
requested e (the spring-dashpot formula of granmc.dem.contact), for several
time steps.  40 pairs per run, their first contact spread uniformly over one
time step.  Prints the table of docs/dem.md.

    /work/venv/bin/python benchmarks/dem_restitution.py
"""
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from granmc.dem.shear.engine import binary_restitution  # noqa: E402

print("| e | dt = t_c / | mean e_measured - e | std over entry phase | max abs deviation |")
print("|---|---|---|---|---|")
for e in (0.5, 0.7, 0.8, 0.9, 0.95):
    for frac in (25, 50, 100, 1000):
        r = binary_restitution(e, 2e4, dt_fraction=frac, phases=40)
        d = r - e
        print(f"| {e:g} | {frac} | {d.mean():+.1e} | {d.std():.1e} | {abs(d).max():.1e} |")
