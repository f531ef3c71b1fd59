"""The solver's linear algebra: Newton's linear solve (granmc.flow.newton.solve_linear)
on both sides of its dense/sparse switch, and the shifted pencil of the stability
test (granmc.flow.stability._Pencil), each against an independent dense solve."""
import numpy as np
import pytest
import scipy.sparse as sps

from granmc.flow.closures import make_closure
from granmc.flow.couette_plates import solve_couette
from granmc.flow.discrete import CouetteSystem
from granmc.flow.newton import DENSE_SOLVE_MAX, solve_linear
from granmc.flow.stability import _Pencil, _start_vector, system_of_result


def _bordered_banded(n, rng):
    """A matrix of the Couette Jacobian's shape: tridiagonal blocks in two fields
    and one dense row and column (the shear stress), with small diagonal entries
    that full partial pivoting would pivot away from."""
    k = (n - 1) // 2
    J = sps.lil_matrix((n, n))
    for off in (0, k):
        for i in range(k):
            for j in (i - 1, i, i + 1):
                if 0 <= j < k:
                    J[i, off + j] = rng.normal()
                    J[k + i, off + j] = rng.normal() * 1e-3 if j == i else rng.normal()
    J[:-1, n - 1] = rng.normal(size=(n - 1, 1))
    J[n - 1, :] = rng.normal(size=(1, n))
    return J.tocsc()


@pytest.mark.parametrize("n", [21, DENSE_SOLVE_MAX + 1, 403])
def test_solve_linear_agrees_with_a_dense_solve(n):
    rng = np.random.default_rng(n)
    J = _bordered_banded(n, rng)
    R = rng.normal(size=n)
    x = solve_linear(J, R)
    ref = np.linalg.solve(J.toarray(), R)
    assert np.max(np.abs(x - ref)) <= 1e-9 * np.max(np.abs(ref))
    assert np.linalg.norm(J @ x - R) <= 1e-10 * np.linalg.norm(R) * np.linalg.cond(J.toarray())


@pytest.mark.parametrize("n", [21, 403])
def test_solve_linear_refuses_a_singular_matrix(n):
    J = _bordered_banded(n, np.random.default_rng(1)).tolil()
    J[3, :] = 0.0
    with pytest.raises((np.linalg.LinAlgError, RuntimeError)):
        solve_linear(J.tocsc(), np.ones(n))


def test_newton_on_the_requested_grid_converges_to_the_dense_solution():
    """The band case on 201 points, whose Jacobian full partial pivoting fills
    in: Newton with solve_linear and Newton with a dense solve reach one
    solution, and each step agrees with the dense step."""
    from granmc.flow import newton as nw
    from granmc.flow.branches import _general_x
    cl = make_closure("lun", 0.95)
    r = solve_couette(cl, L=30, U=1, Q=5e-4, N=0.05, branches="none")
    prob = CouetteSystem(cl, gap=30.0, n=201, z0=-15.0, dU=2.0, Qb=5e-4, Qt=5e-4, N=0.05)
    x0 = _general_x(prob, r.T * 1.05, r.nu, r.S * 0.97)       # a start off the solution
    R, J, _ = prob.residual(x0, jac=True)
    assert J.shape[0] > DENSE_SOLVE_MAX
    dx = solve_linear(J, R)
    assert np.max(np.abs(dx - np.linalg.solve(J.toarray(), R))) <= 1e-10 * np.max(np.abs(dx))
    x, _, _ = nw.newton(prob, x0)
    dense = lambda J, R: np.linalg.solve(J.toarray(), R)      # noqa: E731
    orig = nw.solve_linear
    try:
        nw.solve_linear = dense
        xd, _, _ = nw.newton(prob, x0)
    finally:
        nw.solve_linear = orig
    assert np.max(np.abs(x - xd)) <= 1e-9


def test_the_pencil_is_A_minus_sigma_M():
    """The pencil's LU solves (A - sigma diag(m)) y = b as a dense complex solve
    does, for several shifts on one pattern, with the lid's zero-mass rows."""
    cl = make_closure("lun", 0.95)
    r = solve_couette(cl, L=30, U=1, Q=5e-4, N=0.05, points=31, branches="none")
    tdc, X = system_of_result(r, cl, control="lid")
    A, m = tdc.jacobian(X, sparse=True), tdc.mass_diagonal(X)
    p = _Pencil(A, m)
    b = _start_vector(tdc.size)
    for sigma in (0.0 + 1e-6j, -3e-3 + 2e-4j, 1.0 - 1.0j):
        y = p.lu(sigma).solve(b)
        ref = np.linalg.solve(A.toarray() - sigma * np.diag(m), b)
        assert np.max(np.abs(y - ref)) <= 1e-8 * np.max(np.abs(ref)), sigma
    assert np.array_equal(p.K.diagonal(), A.diagonal().astype(complex))     # not shifted in place


def test_the_kept_ordering_changes_no_result():
    """The ordering is kept per sparsity pattern: a solve with it kept and one
    computing it afresh agree bit for bit, and the store stays bounded."""
    from granmc.flow import newton as nw
    rng = np.random.default_rng(3)
    J = _bordered_banded(403, rng)
    R = rng.normal(size=403)
    nw._ORDERINGS.clear()
    first = solve_linear(J, R)
    again = solve_linear(J, R)
    J2 = J.copy()
    J2.data = J2.data * (1.0 + 0.1 * rng.random(J2.nnz))       # same pattern, other values
    other = solve_linear(J2, R)
    nw._ORDERINGS.clear()
    assert np.array_equal(first, again) and np.array_equal(other, solve_linear(J2, R))
    for n in range(nw.DENSE_SOLVE_MAX + 1, nw.DENSE_SOLVE_MAX + 2 * nw.ORDERINGS_KEPT + 1, 2):
        solve_linear(_bordered_banded(n, rng), np.ones(n))
    assert len(nw._ORDERINGS) == nw.ORDERINGS_KEPT
