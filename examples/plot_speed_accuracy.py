"""
Speed against accuracy: the samplers on one state
=================================================

Relative standard error of a tiny :func:`granmc.estimate` run against its
wall-clock time, for each sampler in :data:`granmc.SAMPLERS`, at a few sample
counts.  The measured numbers of ``docs/performance.md`` come from
``benchmarks/``; this figure only shows the shape of the trade on whatever
machine builds the docs (the first point of each sampler may include JIT
compilation when the numba cache is cold, and is dropped).
"""
import matplotlib.pyplot as plt

import granmc
from granmc.flow.plotting import show_or_save

state = granmc.FlowState.simple_shear(0.3, 0.9, alpha=1.0, T=1.0, G=0.2)
fig, ax = plt.subplots(figsize=(6, 4))
for sampler in granmc.SAMPLERS:
    granmc.estimate(state, samples=1024, sampler=sampler, seed=0)   # warm-up (JIT)
    secs, rel = [], []
    for n in (2**12, 2**14, 2**16):
        est = granmc.estimate(state, samples=n, sampler=sampler, seed=0)
        secs.append(est.seconds)
        rel.append(est.rel_stderr)
    ax.loglog(secs, rel, "o-", label=sampler)
    print(f"{sampler:>16}: rel SE {rel[-1]:.2e} in {secs[-1]:.3f} s")
ax.set_xlabel("wall-clock seconds (this build machine)")
ax.set_ylabel("largest relative standard error")
ax.set_title("granmc.estimate at ν = 0.3, e = 0.9, shear 0.2")
ax.legend(fontsize=8)
ax.grid(alpha=0.3, which="both")
fig.tight_layout()

# as a script: a window, or speed_accuracy.png where no window can open
show_or_save(fig, "speed_accuracy.png")
