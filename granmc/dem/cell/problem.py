"""The ``dem-couette`` problem: the shear cell between bumpy walls simulated by
LAMMPS (:mod:`granmc.dem.cell`), with the granmc Couette solution of the same
cell beside it.

:data:`DEM_COUETTE_SPEC` is the one definition of its inputs (the scene keys
and the sweep parameters); :class:`granmc.dem.DemCouette` validates with the
same ranges.  There is no ``granmc`` subcommand: the scene is the interface.
Pure Python at import.
"""
from __future__ import annotations

import math

from ...names import WALL_LATTICES
from ...problem import Problem
from ...spec import ABSENT, REQUIRED, Input, Spec

__all__ = ["DEM_COUETTE_SPEC", "DemCouetteProblem", "DEM_COUETTE_INPUTS"]

DEM_COUETTE_INPUTS = (
    Input("nu_mean", "float", ABSENT, "mean solid fraction N_flow (pi/6) / (Lx Ly (L - wall_diameter)) "
          "(or give particles)", lo=0.0, hi=0.6, lo_open=True),
    Input("particles", "int", ABSENT, "number of flow spheres (or give nu_mean)", lo=20),
    Input("e", "float", REQUIRED, "restitution of a flow-flow collision", lo=0.0, hi=1.0, lo_open=True,
          hi_open=True),
    Input("e_wall", "float", REQUIRED, "restitution of a flow-wall collision (infinitely massive wall "
          "spheres)", lo=0.0, hi=1.0, lo_open=True),
    Input("L", "float", REQUIRED, "gap between the wall spheres' centre planes", lo=0.0, lo_open=True,
          unit="sigma"),
    Input("U", "float", REQUIRED, "wall speed: the walls move at +-U in x", lo=0.0, lo_open=True),
    Input("Lx", "float", REQUIRED, "periodic length in x (commensurate with the wall lattice)", lo=3.0,
          unit="sigma"),
    Input("Ly", "float", REQUIRED, "periodic length in y (commensurate with the wall lattice)", lo=3.0,
          unit="sigma"),
    Input("wall_diameter", "float", 1.0, "wall-sphere diameter sigma_w", lo=0.0, hi=10.0, lo_open=True,
          unit="sigma"),
    Input("wall_spacing", "float", 1.0, "centre-to-centre spacing of the wall spheres", lo=0.0,
          lo_open=True, unit="sigma"),
    Input("wall_lattice", "str", "square", "lattice of the wall spheres", choices=WALL_LATTICES),
    Input("stiffness", "float", ABSENT, "k_n, force per unit overlap (default 2e4 (2U/L)^2)", lo=0.0,
          lo_open=True),
    Input("strain", "float", 160.0, "nominal strain 2 U t / L (default: 8 relaxation times of the "
          "central shear stress measured at nu_mean 0.3, docs/walls.md 'Steady state')", lo=0.0,
          lo_open=True),
    Input("max_strain", "float", ABSENT, "while a run is not steady, rerun it (same seeds: an "
          "extension) up to this strain", lo=0.0, lo_open=True),
    Input("replicas", "int", 4, "independent runs (seeds spawned from seed); SEs from their scatter",
          lo=1),
    Input("seed", "int", 0, "seed of positions and velocities", lo=0, sweep=False),
    Input("dt_fraction", "float", 50.0, "time step = contact time / dt_fraction", lo=10.0),
    Input("block_strain", "float", 0.1, "nominal strain per averaging block", lo=0.0, lo_open=True),
    Input("bin_width", "float", 0.25, "width of the z bins of the profiles", lo=0.05, hi=2.0,
          unit="sigma"),
    Input("wall_band", "float", 2.0, "the central region is |z| <= (L - wall_diameter)/2 - wall_band",
          lo=0.0, unit="sigma"),
)


def make_couette_case(sc: dict, seed: int | None = None):
    """The :class:`granmc.dem.DemCouette` of a resolved scene (``seed`` overrides)."""
    from .case import DemCouette
    kw = {i.dest: sc[i.dest] for i in DEM_COUETTE_INPUTS if i.dest in sc}
    if seed is not None:
        kw["seed"] = int(seed) % (2 ** 31)
    return DemCouette(**kw)


def check_dem_couette(sc, fail, given) -> None:
    from ...errors import InputError
    try:
        make_couette_case(sc)
    except InputError as exc:
        fail(None, str(exc))


class DemCouetteProblem(Problem):
    """A LAMMPS shear cell between bumpy walls (:data:`DEM_COUETTE_SPEC`)."""

    def case(self, seed: int | None = None):
        return make_couette_case(self.scene, seed)

    def run(self, *, seed: int | None = None, progress=None):
        import warnings as _warnings
        from .predict import predict_cell
        from .run import run_dem_couette
        from ...errors import GranmcWarning
        from ...results import Run
        from ...problem import progress_callback
        from ...progress import progress_bar
        case = self.case(seed)
        progress = progress_callback(progress, False, lambda: progress_bar("dem-couette"))
        with _warnings.catch_warnings():
            _warnings.simplefilter("ignore", GranmcWarning)   # they are in the result's warnings
            res = run_dem_couette(case, progress)     # DemUnavailable: an InputError
        d = res.to_dict()
        d["predictions"] = predictions = predict_cell(case, res)
        method = {"engine": "LAMMPS (granular, walls of fixed spheres moved at +-U, mass 1e12)",
                  "contact": f"linear spring-dashpot, e {case.e:g}, e_wall {case.e_wall:g}",
                  "walls": f"{case.wall_lattice} lattice, spacing {case.wall_spacing:g}, diameter "
                           f"{case.wall_diameter:g}"}
        computed = [{"name": "dem", "kind": "simulation",
                     "reason": f"{case.replicas} x {case.n_flow} flow spheres to strain {case.strain:g}: "
                               "S, N, S/N in the central region, profiles, wall slip and temperature, "
                               "the wall's collisions and the first layer"}]
        if predictions:
            computed.append({"name": "predictions", "kind": "prediction",
                             "reason": f"{', '.join(predictions)}: the granmc Couette solution of "
                                       "the same cell"})
        return Run(kind="dem-couette", result=res, payload=d, text=_couette_cell_text(res, d),
                   method=method, computed=computed, warnings=list(res.warnings), scene=self.scene)


def _couette_cell_text(res, d) -> str:
    def pm(v, se):
        return f"{v:.6g} +- {se:.2g}"
    rows = [("S", pm(d["S"], d["S_stderr"])), ("N", pm(d["N"], d["N_stderr"])),
            ("S/N", pm(d["S_over_N"], d["S_over_N_stderr"])),
            ("S wall", pm(d["S_wall"], d["S_wall_stderr"]))]
    for side in ("bottom", "top"):
        w = d["walls"][side]
        rows.append((f"{side}", f"slip {pm(w['slip'], w['slip_stderr'])}  T {pm(w['T'], w['T_stderr'])}"
                                f"  nu {pm(w['nu'], w['nu_stderr'])}"))
    c = d.get("wall_contacts")
    if c:
        rows.append(("contacts", f"rate {pm(c['collision_rate'], c['collision_rate_stderr'])}  impulse "
                                 f"{pm(c['impulse'], c['impulse_stderr'])}  n_c "
                                 f"{pm(c['contact_density'], c['contact_density_stderr'])}"))
        rows.append(("layer 1", f"registry {c['registry']:.3g} (uniform {c['registry_ideal']:.3g})  sunk "
                                f"{c['sunk_fraction']:.3g} (uniform {c['sunk_fraction_ideal']:.3g})  "
                                f"multiple contacts {c['multiple_contact_fraction']:.3g}"))
    st = d.get("steadiness")
    if st:
        worst = max(st["tests"].items(), key=lambda kv: abs(kv[1]["z"]) if math.isfinite(kv[1]["z"]) else 0.0)
        tau = st.get("relaxation")
        rows.append(("steady", ("yes" if st["steady"] else "NO") + f" (largest |z| {abs(worst[1]['z']):.2f}, "
                     f"{worst[0]}; " + (f"relaxation tau {tau['tau']:.3g} strain" if tau else
                                       "no relaxation measured") + ")"))
    lines = [f"{a:<9} {b}" for a, b in rows]
    for key, p in (d.get("predictions") or {}).items():
        if "error" in p:
            lines.append(f"{key:<24} {p['error']}")
            continue
        s = p["S_over_N"]
        extra = ""
        if "collisions_at_dem_state" in p:
            a = p["collisions_at_dem_state"]
            extra = (f"  at the DEM's wall: impulse {a['impulse']['rel_dev']:+.1%}, n_c "
                     f"{a['contact_density']['rel_dev']:+.1%}")
        lines.append(f"{key:<24} S/N {s['predicted']:.4f} ({s['rel_dev']:+.1%}){extra}")
    return "\n".join(lines)


DEM_COUETTE_SPEC = Spec("dem-couette", DEM_COUETTE_INPUTS,
                        help="plane Couette flow between bumpy walls simulated by LAMMPS, next to the "
                             "granmc Couette solution of the same cell",
                        check=check_dem_couette, build=lambda sc: DemCouetteProblem(sc))
DemCouetteProblem.spec = DEM_COUETTE_SPEC
