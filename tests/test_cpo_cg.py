"""Conjugate gradient and the Fisher-vector product (quasinav.safe.cg)."""

import math

import pytest
import torch

from quasinav.safe import conjugate_gradient, make_fvp
from quasinav.validation.toy_cmdp import make_actor, synthetic_batch


@pytest.fixture
def float64():
    old = torch.get_default_dtype()
    torch.set_default_dtype(torch.float64)
    yield
    torch.set_default_dtype(old)


def _kl(actor, td):
    old = actor.build_dist_from_params(td)
    new = actor.get_dist(td.copy())
    return torch.distributions.kl_divergence(old, new).mean()


def _dense(fvp, n):
    return torch.stack([fvp(e) for e in torch.eye(n)], dim=1)


def _mlp_policy_fisher(seed):
    torch.manual_seed(seed)
    actor = make_actor(3, 2, hidden=(8,))
    td = synthetic_batch(actor, 3, [16])
    params = list(actor.parameters())
    n = sum(p.numel() for p in params)
    return actor, td, params, n


def test_fvp_matches_gauss_newton_fisher(float64):
    """Double-backward FVP == mean_i J_i^T diag(1/sigma^2) J_i on the means, 2 on the log-stds."""
    actor, td, params, n = _mlp_policy_fisher(0)
    fisher = _dense(make_fvp(_kl(actor, td), params, damping=0.0), n)
    td2 = td.copy()
    actor.module[0](td2)  # writes loc / scale
    loc, scale = td2["loc"], td2["scale"]
    gn = torch.zeros(n, n)
    for i in range(loc.shape[0]):
        for j in range(loc.shape[1]):
            row = torch.cat([gr.reshape(-1) for gr in torch.autograd.grad(
                loc[i, j], params, retain_graph=True, materialize_grads=True)])
            gn += torch.outer(row, row) / scale[i, j].detach() ** 2
    gn /= loc.shape[0]
    n_scale = params[-1].numel()
    gn[-n_scale:, -n_scale:] += 2 * torch.eye(n_scale)
    torch.testing.assert_close(fisher, gn, rtol=1e-6, atol=1e-9)
    assert torch.allclose(fisher, fisher.T, atol=1e-10)
    assert torch.linalg.eigvalsh(fisher).min() >= -1e-10


@pytest.mark.parametrize("distribution", ["normal", "tanh_normal"])
def test_fvp_analytic_state_independent_gaussian(float64, distribution):
    torch.manual_seed(1)
    actor = make_actor(2, 3, hidden=None, distribution=distribution)
    with torch.no_grad():
        actor.module[0].module[1].state_independent_scale.copy_(torch.tensor([-1.0, 0.0, 0.5]))
    td = synthetic_batch(actor, 2, [10])
    params = list(actor.parameters())
    sigma = torch.exp(torch.tensor([-1.0, 0.0, 0.5]))
    expected = torch.diag(torch.cat([1 / sigma**2, torch.full((3,), 2.0)]))
    fisher = _dense(make_fvp(_kl(actor, td), params, damping=0.0), 6)
    torch.testing.assert_close(fisher, expected, rtol=1e-6, atol=1e-9)
    damped = _dense(make_fvp(_kl(actor, td), params, damping=0.1), 6)
    torch.testing.assert_close(damped, expected + 0.1 * torch.eye(6), rtol=1e-6, atol=1e-9)


def test_cg_matches_direct_solve(float64):
    actor, td, params, n = _mlp_policy_fisher(2)
    fvp = make_fvp(_kl(actor, td), params, damping=0.1)
    H = _dense(fvp, n)
    g = torch.randn(n)
    exact = torch.linalg.solve(H, g)

    def rel_err(iters):
        x, _ = conjugate_gradient(fvp, g, iters=iters, tol=0.0)
        return float(torch.linalg.vector_norm(x - exact) / torch.linalg.vector_norm(exact))

    assert rel_err(n) < 1e-4
    assert rel_err(10) < 1e-2
    # CG minimises the H-norm of the error: it must not increase with the iteration count
    energy = []
    for k in range(1, 16):
        x, info = conjugate_gradient(fvp, g, iters=k, tol=0.0)
        e = x - exact
        energy.append(float(e @ H @ e))
        assert info.iterations == k
    assert all(b <= a * (1 + 1e-9) for a, b in zip(energy, energy[1:]))
    x, info = conjugate_gradient(fvp, g, iters=15, tol=0.0)
    true_res = float(torch.linalg.vector_norm(H @ x - g) / torch.linalg.vector_norm(g))
    assert true_res == pytest.approx(info.relative_residual, rel=1e-3, abs=1e-8)
    assert info.relative_residual < 1e-2


def test_cg_zero_rhs_and_tolerance(float64):
    A = torch.diag(torch.tensor([1.0, 2.0, 3.0]))
    x, info = conjugate_gradient(lambda v: A @ v, torch.zeros(3), iters=10)
    assert torch.equal(x, torch.zeros(3)) and info.iterations == 0
    x, info = conjugate_gradient(lambda v: A @ v, torch.ones(3), iters=10, tol=1e-20)
    assert info.iterations == 3  # exact in n steps, then r^T r < tol stops it
    torch.testing.assert_close(A @ x, torch.ones(3))


def test_cg_stops_on_non_positive_curvature():
    A = torch.diag(torch.tensor([1.0, -1.0]))
    x, info = conjugate_gradient(lambda v: A @ v, torch.tensor([1.0, 1.0]), iters=5)
    assert info.iterations == 0 and torch.isfinite(x).all()


def test_bad_arguments_raise():
    with pytest.raises(ValueError, match="iters"):
        conjugate_gradient(lambda v: v, torch.ones(2), iters=0)
    mu = torch.zeros(2, requires_grad=True)
    with pytest.raises(ValueError, match="damping"):
        make_fvp(0.5 * (mu**2).sum(), [mu], damping=-1.0)
    with pytest.raises(ValueError, match="damping"):
        make_fvp(0.5 * (mu**2).sum(), [mu], damping=math.nan)
