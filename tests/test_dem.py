"""DemShear's inputs: a case LAMMPS could not run is refused before LAMMPS starts."""
import pytest

from granmc.dem import DemShear
from granmc.errors import InputError


def test_a_run_longer_than_lammps_can_count_is_refused():
    """stiffness 1e300 made a time step of 1e-150 and a LAMMPS step count past its 64-bit
    integers (an internal error): the case refuses it with the step count and the way out."""
    with pytest.raises(InputError, match=r"would take 9e\+151 time steps .* at most 1e\+10"):
        DemShear(nu=0.3, e=0.9, stiffness=1e300, strain=4)
    DemShear(nu=0.3, e=0.9, stiffness=1e6, strain=4)        # 6e6 steps: accepted
