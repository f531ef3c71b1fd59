"""Theory layer: the state and its validation, the radial distribution g0, the
collision rule (5)-(6), the pair distribution f2 (37)/(38) and the closed forms
(40)-(42).  Imports only the base layer (:mod:`granmc.errors`,
:mod:`granmc.results`, :mod:`granmc._numba`)."""
