"""The names users choose from (base layer, imports nothing heavy).

The command line's ``--help`` and the input specifications
(:mod:`granmc.spec`) need these words without importing numpy or numba.
The closures and the wall models are plug-in families
(:class:`granmc.registry.Family`): one entry each, with its help, its own
inputs and where it is implemented, and every list, description, choice and
builder derives from that entry.  The other names are plain tuples whose
implementations take them from here; ``tests/test_spec.py`` checks that
every name has its implementation.
"""
from .registry import Entry, Family

#: g0(nu) contact-value models (granmc.theory.g0.get_g0 builds ``impl(**params)``)
G0 = Family("g0", (
    Entry("carnahan-starling", "Carnahan-Starling, eq (10) of Jenkins & Savage (1983); finite up to "
          "nu = 1 (states stop at the densest packing, 0.7405)",
          "granmc.theory.g0:CarnahanStarling"),
    Entry("lun-savage", "Lun & Savage (1986), (1 - nu/nu_max)^(-2.5 nu_max); diverges at nu_max "
          "(0.64)", "granmc.theory.g0:LunSavage", optional=("nu_max",)),
    Entry("torquato", "Torquato (1995): Carnahan-Starling below freezing (0.49), diverges at 0.64",
          "granmc.theory.g0:Torquato"),
    Entry("ma-ahmadi", "Ma & Ahmadi (1986); diverges at 0.64356", "granmc.theory.g0:MaAhmadi"),
))
G0_NAMES = G0.names
DEFAULT_G0 = "carnahan-starling"
#: pair distributions: linearised (38) or untruncated (37) (granmc.theory.f2)
F2_KINDS = ("linear", "exact")
#: Monte Carlo samplers (granmc.integrals.estimator chooses the integrals of
#: each; ``impl`` is its sampling kernel), and "auto".  Tags: ``split`` (the
#: integrand split exactly into its isotropic, grad-u and grad-T parts, so only
#: the parts the outputs need are computed), ``side-tally`` (a split run
#: without the grad-T part tallies the negative weights in a side run)
SAMPLER_FAMILY = Family("sampler", (
    Entry("plain", "Maxwellian pairs and contact directions drawn uniformly; the reference",
          "granmc.integrals.samplers:_chunk_plain"),
    Entry("importance", "contact directions drawn by the collision kernel (k.g)+",
          "granmc.integrals.samplers:_chunk_importance"),
    Entry("symmetric", "importance with pairs symmetrised k -> -k (odd terms cancel)",
          "granmc.integrals.samplers:_chunk_symmetric", tags=frozenset({"split", "side-tally"})),
    Entry("tilted", "symmetric with the relative speed drawn from g^4 exp(-g^2/4)",
          "granmc.integrals.samplers:_chunk_symmetric", tags=frozenset({"split", "side-tally"})),
    Entry("linear-response", "the isotropic, grad-u and grad-T parts of (38) as separate tilted "
          "integrals", "granmc.integrals.samplers:_chunk_symmetric",
          tags=frozenset({"split", "side-tally"})),
    Entry("rqmc", "randomised quasi-Monte Carlo (scrambled Sobol', 16 scramblings) on the tilted "
          "integrand", "granmc.integrals.qmc:rqmc_integrals", tags=frozenset({"split"})),
))
SAMPLERS = SAMPLER_FAMILY.names
SAMPLER_CHOICES = SAMPLERS + ("auto",)
DEFAULT_SAMPLER = "auto"
#: an estimate's sample count when no accuracy target is given, and the cap of
#: rtol and time_budget runs (the spec's defaults and the library's)
DEFAULT_SAMPLES = 1 << 22
DEFAULT_MAX_SAMPLES = 2_000_000_000
#: the ten outputs of an estimate, and the aliases "P" and "q" (all their components)
OUTPUT_NAMES = ("P_xx", "P_yy", "P_zz", "P_xy", "P_xz", "P_yz", "q_x", "q_y", "q_z", "gamma")
OUTPUT_ALIASES = {"P": OUTPUT_NAMES[:6], "q": OUTPUT_NAMES[6:9]}
#: closures of the shear solver: each builder is called as
#: ``build(e, alpha=, g0=, nu_max=, mfix_alpha=, **mc_kw)`` with only the
#: inputs its entry takes (granmc.flow.closures.make_closure)
CLOSURES = Family("closure", (
    Entry("closed", "Jenkins & Savage (1983) closed forms (40)-(42) with anisotropy alpha",
          "granmc.flow.closures:ClosedFormClosure.from_inputs", params=("alpha",),
          tags=frozenset({"js83"})),
    Entry("mc", "Monte Carlo estimates of the coefficients of (40)-(42) (the estimator at rtol)",
          "granmc.flow.mc_closure:MCClosure.from_inputs", params=("alpha",),
          tags=frozenset({"js83", "estimator"})),
    Entry("lun", "Lun, Savage, Jeffrey & Chepurniy (1984), streaming + collisional",
          "granmc.flow.lun:LunClosure.from_inputs", tags=frozenset({"lun84"})),
    Entry("lun-collisional", "the collisional part of Lun et al. (1984)",
          "granmc.flow.lun:LunCollisionalClosure.from_inputs", tags=frozenset({"lun84"})),
    Entry("lun-mfix", "MFIX's variant of Lun et al.: viscosity x (2 + ALPHA)/3",
          "granmc.flow.lun:LunClosure.mfix", params=("mfix_alpha",),
          tags=frozenset({"lun84"})),
    Entry("garzo-dufty", "Garzó & Dufty (1999), Enskog for any restitution (first Sonine, a2(e) "
          "kept), with the heat flux's density-gradient term",
          "granmc.flow.garzo_dufty:GarzoDuftyClosure.from_inputs", tags=frozenset({"gd99"})),
))
CLOSURE_NAMES = CLOSURES.names
#: the estimator's relative accuracy for the coefficients of closure "mc"
DEFAULT_MC_RTOL = 2e-3
#: MFIX's default ALPHA in the (2 + ALPHA)/3 viscosity factor of closure "lun-mfix"
MFIX_ALPHA = 1.6
#: solver paths of the Couette solver (granmc.flow.couette_plates)
PATHS = ("auto", "scaling", "general")
#: the inputs of the plate problem under gravity a branch can be followed in
#: (granmc.flow.continuation.follow_couette_gravity; a scene names G "gravity")
GRAVITY_FOLLOW_PARAMETERS = ("G", "N", "U", "L", "Q_bottom", "Q_top")

#: the f1 of the uniform-shear rheology a homogeneous-shear scene predicts beside its simulation
#: (granmc.flow.uniform_shear.uniform_shear_prediction)
UNIFORM_SHEAR_F1 = ("grad", "gaussian", "none")

#: one line per name, for ``granmc list`` and the docs
DESCRIPTIONS = {
    "g0": G0.descriptions(),
    "f2": {
        "linear": "the linearised pair distribution (38) of Jenkins & Savage",
        "exact": "the untruncated Maxwellian pair product (37) (plain sampler only)",
    },
    "sampler": {**SAMPLER_FAMILY.descriptions(),
                "auto": "the fastest to the accuracy asked (docs/performance.md, 'The auto method')"},
    "closure": CLOSURES.descriptions(),
}
#: wall models of the Couette solver (granmc.flow.walls.make_wall builds
#: ``impl(**params)`` with the scene's names: ``params`` required, ``optional``
#: may be left out)
WALLS = Family("wall", (
    Entry("specified", "the plates of Jenkins & Savage (1983, section 7): u = +-U and the energy "
          "flux Q imposed",
          "granmc.flow.walls:SpecifiedWall", optional=("Q",)),
    Entry("johnson-jackson", "Johnson & Jackson (1987): slip stress and energy flux with specularity "
          "phi and wall restitution e_w (the MFIX/OpenFOAM wall)",
          "granmc.flow.walls:JohnsonJacksonWall", params=("specularity", "e_wall"),
          optional=("nu_max",)),
    Entry("bumpy", "a wall of fixed spheres: slip stress and energy flux as collision integrals "
          "with the wall spheres (granmc.integrals.wall)", "granmc.flow.bumpy:BumpyWall",
          params=("e_wall", "diameter", "spacing"), optional=("lattice", "integrals", "contact")),
))
WALL_NAMES = WALLS.names
WALL_LATTICES = ("square", "hexagonal")
DESCRIPTIONS["wall"] = WALLS.descriptions()
