"""The names users choose from, as plain tuples (base layer, imports nothing).

The command line's ``--help`` and the input specifications
(:mod:`granmc.spec`) need these words without importing numpy or numba; the
registries that implement them (:data:`granmc.theory.g0.G0_MODELS`,
:data:`granmc.integrals.estimator.SAMPLERS`,
:data:`granmc.flow.closures.CLOSURE_NAMES`, ...) take them from here, and
``tests/test_spec.py`` checks that every name has its implementation.
"""

#: g0(nu) contact-value models (granmc.theory.g0)
G0_NAMES = ("carnahan-starling", "lun-savage", "torquato", "ma-ahmadi")
DEFAULT_G0 = "carnahan-starling"
#: pair distributions: linearised (38) or untruncated (37) (granmc.theory.f2)
F2_KINDS = ("linear", "exact")
#: Monte Carlo samplers (granmc.integrals.estimator), and "auto"
SAMPLERS = ("plain", "importance", "symmetric", "tilted", "linear-response", "rqmc")
SAMPLER_CHOICES = SAMPLERS + ("auto",)
DEFAULT_SAMPLER = "auto"
#: an estimate's sample count when no accuracy target is given, and the cap of
#: rtol and time_budget runs (the spec's defaults and the library's)
DEFAULT_SAMPLES = 1 << 22
DEFAULT_MAX_SAMPLES = 2_000_000_000
#: the ten outputs of an estimate, and the aliases "P" and "q" (all their components)
OUTPUT_NAMES = ("P_xx", "P_yy", "P_zz", "P_xy", "P_xz", "P_yz", "q_x", "q_y", "q_z", "gamma")
OUTPUT_ALIASES = {"P": OUTPUT_NAMES[:6], "q": OUTPUT_NAMES[6:9]}
#: closures of the shear solver (granmc.flow.closures)
CLOSURE_NAMES = ("closed", "mc", "lun", "lun-collisional", "lun-mfix")
#: solver paths of the Couette solver (granmc.flow.shear)
PATHS = ("auto", "scaling", "general")

#: one line per name, for ``granmc list`` and the docs
DESCRIPTIONS = {
    "g0": {
        "carnahan-starling": "Carnahan-Starling (seed eq 10); finite at every nu < 1",
        "lun-savage": "Lun & Savage (1986), (1 - nu/nu_max)^(-2.5 nu_max); diverges at nu_max (0.64)",
        "torquato": "Torquato (1995): Carnahan-Starling below freezing (0.49), diverges at 0.64",
        "ma-ahmadi": "Ma & Ahmadi (1986); diverges at 0.64356",
    },
    "f2": {
        "linear": "the linearised pair distribution (38) of Jenkins & Savage",
        "exact": "the untruncated Maxwellian pair product (37) (plain sampler only)",
    },
    "sampler": {
        "plain": "Maxwellian pairs and contact directions drawn uniformly; the reference",
        "importance": "contact directions drawn by the collision kernel (k.g)+",
        "symmetric": "importance with pairs symmetrised k -> -k (odd terms cancel)",
        "tilted": "symmetric with the relative speed drawn from g^4 exp(-g^2/4)",
        "linear-response": "the isotropic, grad-u and grad-T parts of (38) as separate tilted integrals",
        "rqmc": "randomised quasi-Monte Carlo (scrambled Sobol', 16 scramblings) on the tilted integrand",
        "auto": "the fastest to the accuracy asked (docs/performance.md, 'The auto method')",
    },
    "closure": {
        "closed": "Jenkins & Savage (1983) closed forms (40)-(42) with anisotropy alpha",
        "mc": "Monte Carlo estimates of the coefficients of (40)-(42) (the estimator at rtol)",
        "lun": "Lun, Savage, Jeffrey & Chepurniy (1984), streaming + collisional",
        "lun-collisional": "the collisional part of Lun et al. (1984)",
        "lun-mfix": "MFIX's variant of Lun et al.: viscosity x (2 + ALPHA)/3",
    },
}
#: wall models of the Couette solver (granmc.flow.walls) and the bumpy walls' lattices
WALL_NAMES = ("specified", "johnson-jackson", "bumpy")
WALL_LATTICES = ("square", "hexagonal")
DESCRIPTIONS["wall"] = {
    "specified": "the seed's plates: u = +-U and the energy flux Q imposed (section 7)",
    "johnson-jackson": "Johnson & Jackson (1987): slip stress and energy flux with specularity phi "
                       "and wall restitution e_w (the MFIX/OpenFOAM wall)",
    "bumpy": "a wall of fixed spheres: slip stress and energy flux as collision integrals with the "
             "wall spheres (granmc.integrals.wall)",
}
