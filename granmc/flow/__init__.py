"""Flow layer: closure objects (closed form, Lun, Monte Carlo) and the plane
shear-flow solver.  Imports the integrals, theory and base layers."""
