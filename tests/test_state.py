"""FlowState: value equality and a consistent hash."""
import numpy as np
import pytest

import granmc as g


BASE = dict(nu=0.3, e=0.8, alpha=1.2, T=1.5, grad_u=[[0, 0, 0.2], [0, 0.01, 0], [0, 0, 0]],
            grad_T=[0, 0, 0.1], grad_nu=[0.01, 0, 0], sigma=1.0, m=1.0)


def test_equal_states_are_equal_and_hash_equal():
    a = g.FlowState(**BASE)
    b = g.FlowState(**{**BASE, "grad_u": np.array(BASE["grad_u"], dtype=float)})
    assert a == b and hash(a) == hash(b) and not (a != b)
    assert len({a, b}) == 1 and {a: 1}[b] == 1
    # -0.0 and 0.0 are the same state
    c = g.FlowState(**{**BASE, "grad_T": [-0.0, -0.0, 0.1]})
    assert c == a and hash(c) == hash(a)
    assert a == a.replace() and hash(a.replace()) == hash(a)
    assert (a == "not a state") is False


@pytest.mark.parametrize("change", [
    dict(nu=0.31), dict(e=0.81), dict(alpha=1.0), dict(T=1.6), dict(sigma=1.1), dict(m=2.0),
    dict(grad_u=[[0, 0, 0.2], [0, 0.01, 0], [0, 0, 1e-12]]), dict(grad_T=[0, 1e-9, 0.1]),
    dict(grad_nu=[0.01, 0, 1e-9]), dict(g0="ma-ahmadi"), dict(g0="lun-savage"),
])
def test_any_field_changes_equality(change):
    a = g.FlowState(**BASE)
    b = a.replace(**change)
    assert a != b and not (a == b)
    assert len({a, b}) == 2


def test_lun_savage_nu_max_is_part_of_the_state():
    a = g.FlowState(0.3, 0.8, g0="lun-savage", nu_max=0.6)
    b = g.FlowState(0.3, 0.8, g0="lun-savage", nu_max=0.62)
    assert a != b and a == g.FlowState(0.3, 0.8, g0="lun-savage", nu_max=0.6)


def test_arrays_are_read_only():
    a = g.FlowState(**BASE)
    with pytest.raises(ValueError):
        a.grad_u[0, 0] = 1.0
