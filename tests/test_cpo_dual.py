"""The CPO dual (quasinav.safe.dual) against a generic QCQP solver, KKT, the sign regression, edge cases."""

import math

import numpy as np
import pytest
from scipy.optimize import minimize

from quasinav.safe import solve_cpo_dual, step_coefficients

DELTA = 0.01


def _problem(rng, n=6):
    m = rng.normal(size=(n, n))
    H = m @ m.T / n + 0.1 * np.eye(n)
    g = rng.normal(size=n)
    b = rng.normal(size=n) * 10 ** rng.uniform(-1.5, 0.5)
    c = rng.uniform(-0.3, 0.3)
    return H, g, b, c


def _qrs(H, g, b):
    hg, hb = np.linalg.solve(H, g), np.linalg.solve(H, b)
    return g @ hg, g @ hb, b @ hb, hg, hb


def _step(H, g, b, c, direction="cpo"):
    q, r, s, hg, hb = _qrs(H, g, b)
    co = step_coefficients(direction, q, r, s, c, DELTA)
    return co.coef_g * hg - co.coef_b * hb, co.dual


def _slsqp(H, g, b, c):
    cons = [
        {"type": "ineq", "fun": lambda x: -(c + b @ x), "jac": lambda x: -b},
        {"type": "ineq", "fun": lambda x: DELTA - 0.5 * x @ H @ x, "jac": lambda x: -H @ x},
    ]
    res = minimize(lambda x: -g @ x, np.zeros_like(g), jac=lambda x: -g, constraints=cons,
                   method="SLSQP", options={"ftol": 1e-14, "maxiter": 1000})
    return res.x


def test_dual_matches_slsqp_on_random_problems():
    rng = np.random.default_rng(0)
    seen, checked = set(), 0
    for _ in range(300):
        H, g, b, c = _problem(rng)
        x, dual = _step(H, g, b, c)
        seen.add(dual.case)
        q, r, s, hg, hb = _qrs(H, g, b)
        if dual.case == 0:  # infeasible: pure natural cost descent
            np.testing.assert_allclose(x, -math.sqrt(2 * DELTA / s) * hb, rtol=1e-10)
            assert c + b @ x > 0
            continue
        if dual.case == 3:
            np.testing.assert_allclose(x, math.sqrt(2 * DELTA / q) * hg, rtol=1e-10)
        ref = _slsqp(H, g, b, c)
        # feasible and at least as good as the generic solver, and the same point
        assert c + b @ x <= 1e-9
        assert 0.5 * x @ H @ x <= DELTA * (1 + 1e-9)
        assert g @ x >= g @ ref - 1e-7
        assert np.linalg.norm(x - ref) <= 1e-4 * np.linalg.norm(ref)
        checked += 1
    assert {0, 1, 2, 3} <= seen
    assert checked >= 200


def test_kkt_conditions_in_cases_1_and_2():
    rng = np.random.default_rng(1)
    n_checked = 0
    for _ in range(200):
        H, g, b, c = _problem(rng)
        x, dual = _step(H, g, b, c)
        if dual.case not in (1, 2):
            continue
        n_checked += 1
        assert dual.lam > 0 and dual.nu >= 0
        assert 0.5 * x @ H @ x == pytest.approx(DELTA, rel=1e-8)
        assert c + b @ x <= 1e-10
        assert dual.nu * (c + b @ x) == pytest.approx(0.0, abs=1e-10)
        # stationarity of the Lagrangian: g - nu b - lam H x = 0
        np.testing.assert_allclose(g - dual.nu * b, dual.lam * H @ x, atol=1e-9)
    assert n_checked > 100


def test_sign_regression_example():
    """Reference safe-rl.md test 5: pins the maximisation convention."""
    H, g, b, c = np.eye(2), np.array([1.0, 0.0]), np.array([1.0, 1.0]) / math.sqrt(2), 0.05
    x, dual = _step(H, g, b, c)
    assert dual.case == 1
    assert dual.lam == pytest.approx(5.34522, abs=1e-5)
    assert dual.nu == pytest.approx(0.97437, abs=1e-5)
    np.testing.assert_allclose(x, [0.058186, -0.128897], atol=1e-6)
    assert c + b @ x == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(x, _slsqp(H, g, b, c), atol=1e-6)
    # the omnisafe/safepo formulas (r of the wrong sign) give an infeasible step
    q, r, s, hg, hb = _qrs(H, g, b)
    wrong = step_coefficients("cpo", q, -r, s, c, DELTA)
    x_wrong = wrong.coef_g * hg - wrong.coef_b * hb
    np.testing.assert_allclose(x_wrong, [0.14142, 0.0], atol=1e-5)
    assert c + b @ x_wrong == pytest.approx(0.15, abs=1e-5)


@pytest.mark.parametrize(
    "q, r, s, c, case",
    [
        (1.0, 0.3, 1.0, 0.0, None),  # c = 0 exactly (treated as feasible)
        (1.0, 0.0, 1e-15, -0.1, 4),  # s -> 0, feasible: TRPO
        (1.0, 0.0, 1e-15, 0.1, -1),  # b ~ 0 and violated: skip
        (1.0, 0.0, 0.0, 0.0, 4),  # b = 0, c = 0
        (1e-30, 0.0, 1.0, 0.05, 1),  # q ~ 0, violated
        (0.0, 0.0, 1.0, -0.05, 2),  # g = 0, feasible
        (0.0, 0.0, 1.0, -1.0, 3),  # g = 0, whole trust region feasible
        (1.0, 2.0, 1.0, 0.05, 1),  # A = q - r^2/s < 0 from an inexact CG
        (1.0, 0.5, 12.5, 0.5, 1),  # B == 0 exactly: boundary touches the trust region
        (1.0, 0.5, 1e-4, 10.0, 0),  # hopeless: recovery
    ],
)
@pytest.mark.parametrize("direction", ["cpo", "trpo", "pcpo"])
def test_edge_cases_finite(q, r, s, c, case, direction):
    co = step_coefficients(direction, q, r, s, c, DELTA)
    d = co.dual
    assert all(math.isfinite(v) for v in (co.coef_g, co.coef_b, d.lam, d.nu, d.A))
    assert d.A >= 0
    if case is not None:
        assert d.case == case
    if direction == "cpo" and d.case == -1:
        assert co.coef_g == co.coef_b == 0.0


def test_g_zero_violated_goes_to_the_boundary():
    """q = r = 0, c > 0: the min-KL point on the constraint boundary, x = -(c/s) H^-1 b."""
    co = step_coefficients("cpo", 0.0, 0.0, 4.0, 0.1, DELTA)
    assert co.dual.case == 1
    assert co.coef_b == pytest.approx(0.1 / 4.0)


def test_pcpo_projects_trpo_step_onto_the_constraint():
    rng = np.random.default_rng(3)
    H, g, b, _ = _problem(rng)
    q, r, s, hg, hb = _qrs(H, g, b)
    x_trpo, _ = _step(H, g, b, 0.0, "trpo")
    c = -(b @ x_trpo) + 0.05  # the TRPO step would violate the linearised constraint by 0.05
    x, _ = _step(H, g, b, c, "pcpo")
    assert c + b @ x == pytest.approx(0.0, abs=1e-10)
    c_loose = -(b @ x_trpo) - 0.05  # TRPO step already satisfies it: unchanged
    np.testing.assert_allclose(_step(H, g, b, c_loose, "pcpo")[0], x_trpo)


@pytest.mark.parametrize("bad", [0.0, -0.01, float("nan"), float("inf")])
def test_bad_target_kl_raises(bad):
    with pytest.raises(ValueError, match="target_kl"):
        solve_cpo_dual(1.0, 0.0, 1.0, 0.0, bad)


def test_non_finite_input_raises():
    with pytest.raises(ValueError, match="r must be finite"):
        solve_cpo_dual(1.0, float("nan"), 1.0, 0.0, DELTA)
    with pytest.raises(ValueError, match="direction"):
        step_coefficients("sac", 1.0, 0.0, 1.0, 0.0, DELTA)
