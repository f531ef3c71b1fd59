"""Integrals layer: random streams, the Monte Carlo and randomized-QMC sampler
kernels, the deterministic quadrature reference and the estimator.  Imports the
theory layer and the base layer, nothing above."""
