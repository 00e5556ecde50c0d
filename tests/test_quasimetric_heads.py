"""Property tests for the quasimetric heads (quasinav.quasimetrics)."""

from __future__ import annotations

import itertools

import pytest
import torch

from quasinav.quasimetrics import (
    AsymmetricNormHead,
    IQEHead,
    MRNHead,
    StateActionEmbedding,
    SumHead,
    interval_union_length,
    latent_dynamics_loss,
)

DIM = 16
HEADS = {
    "asym_norm": lambda: AsymmetricNormHead(DIM),
    "iqe_sum": lambda: IQEHead(DIM, components=4, reduction="sum"),
    "iqe_maxmean": lambda: IQEHead(DIM, components=4),
    "mrn": lambda: MRNHead(DIM),
    "asym_norm+iqe": lambda: SumHead(AsymmetricNormHead(DIM), IQEHead(DIM, components=4)),
}


def _randomised(name: str, seed: int) -> torch.nn.Module:
    """A head with random (not initial) parameters."""
    torch.manual_seed(seed)
    head = HEADS[name]()
    with torch.no_grad():
        for p in head.parameters():
            p.copy_(3.0 * torch.randn_like(p))
    return head


def _triples(n: int, seed: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Random triples plus adversarial ones: midpoints, near-collinear, ties, duplicates."""
    g = torch.Generator().manual_seed(seed)
    x, y, z = (torch.randn(n, DIM, generator=g, dtype=torch.float64) for _ in range(3))
    m = n // 4
    t = torch.rand(m, 1, generator=g, dtype=torch.float64)
    # near-collinear: y on the segment x -> z, up to tiny noise
    y[:m] = x[:m] + t * (z[:m] - x[:m]) + 1e-6 * torch.randn(m, DIM, generator=g, dtype=torch.float64)
    # exact midpoints
    y[m : 2 * m] = 0.5 * (x[m : 2 * m] + z[m : 2 * m])
    # integer grids: many tied coordinates
    for v in (x, y, z):
        v[2 * m : 3 * m] = torch.randint(-2, 3, (m, DIM), generator=g).double()
    # duplicated points
    y[3 * m : 3 * m + m // 2] = x[3 * m : 3 * m + m // 2]
    z[3 * m + m // 2 :] = y[3 * m + m // 2 :]
    return x, y, z


@pytest.mark.parametrize("name", HEADS)
@pytest.mark.parametrize("seed", [0, 1])
def test_identity_and_non_negativity(name, seed):
    head = _randomised(name, seed).double()
    x = torch.randn(64, DIM, dtype=torch.float64)
    y = torch.randn(64, DIM, dtype=torch.float64)
    with torch.no_grad():
        assert head(x, x).abs().max() <= 1e-6
        assert torch.diagonal(head.pairwise(x, x)).abs().max() <= 1e-6
        assert head(x, y).min() >= -1e-6
        assert head.pairwise(x, y).min() >= -1e-6
    assert head.guaranteed_quasimetric


@pytest.mark.parametrize("name", HEADS)
@pytest.mark.parametrize("seed", [0, 1])
def test_triangle_inequality(name, seed):
    head = _randomised(name, seed).double()
    x, y, z = _triples(12_000, seed)
    with torch.no_grad():
        dxz, dxy, dyz = head(x, z), head(x, y), head(y, z)
    slack = dxy + dyz - dxz
    assert slack.min() >= -1e-5 * (1 + dxz.abs().max())


@pytest.mark.parametrize("name", HEADS)
def test_broadcasting_and_pairwise_shapes(name):
    head = _randomised(name, 0)
    x, y = torch.randn(4, 1, DIM), torch.randn(1, 5, DIM)
    d = head(x, y)
    assert d.shape == (4, 5)
    table = head.pairwise(x[:, 0], y[0])
    torch.testing.assert_close(table, d, atol=1e-5, rtol=1e-5)
    assert head(torch.randn(3, 2, DIM), torch.randn(DIM)).shape == (3, 2)


@pytest.mark.parametrize("name", HEADS)
def test_edges_equal_the_heads_distances_between_the_edges_nodes(name):
    head = _randomised(name, 0)
    x, _, _ = _triples(40, 3)  # ties and duplicates included: IQE sorts each node once for all its edges
    z = x.float()
    g = torch.Generator().manual_seed(0)
    src, dst = torch.randint(0, 40, (300,), generator=g), torch.randint(0, 40, (300,), generator=g)
    torch.testing.assert_close(head.edges(z, src, dst), head(z[src], z[dst]), atol=1e-6, rtol=1e-6)
    with pytest.raises(ValueError, match="edges expects"):
        head.edges(z, src, dst[:-1])


@pytest.mark.parametrize("name", HEADS)
def test_from_nodes_equals_the_heads_distances_from_the_edges_sources(name):
    head = _randomised(name, 0)
    x, y, _ = _triples(300, 4)  # ties and duplicates included
    g = torch.Generator().manual_seed(1)
    z, src = x[:40].float(), torch.randint(0, 40, (300,), generator=g)
    assert torch.equal(head.from_nodes(z, src, y.float()), head(z[src], y.float()))  # the same arithmetic
    with pytest.raises(ValueError, match="from_nodes expects"):
        head.from_nodes(z, src[:-1], y.float())


@pytest.mark.parametrize("name", HEADS)
def test_bad_shape_raises(name):
    head = HEADS[name]()
    with pytest.raises(ValueError, match=f"\\(\\.\\.\\., {DIM}\\)"):
        head(torch.randn(3, DIM + 1), torch.randn(3, DIM + 1))
    with pytest.raises(ValueError, match="pairwise"):
        head.pairwise(torch.randn(DIM), torch.randn(DIM))


@pytest.mark.parametrize("name", [n for n in HEADS if HEADS[n]().positively_homogeneous])
def test_positive_homogeneity(name):
    head = _randomised(name, 3).double()
    x, y = torch.randn(256, DIM, dtype=torch.float64), torch.randn(256, DIM, dtype=torch.float64)
    with torch.no_grad():
        for c in (0.1, 2.0, 37.5):
            torch.testing.assert_close(head(c * x, c * y), c * head(x, y))


@pytest.mark.parametrize("name", HEADS)
def test_asymmetry_is_representable(name):
    head = _randomised(name, 4)
    x, y = torch.randn(256, DIM), torch.randn(256, DIM)
    with torch.no_grad():
        assert (head(x, y) - head(y, x)).abs().max() > 1e-2


def test_asym_norm_symmetric_at_half_is_half_l1():
    head = AsymmetricNormHead(DIM, init_w=0.5)
    x, y = torch.randn(128, DIM), torch.randn(128, DIM)
    with torch.no_grad():
        torch.testing.assert_close(head(x, y), head(y, x))
        torch.testing.assert_close(head(x, y), 0.5 * (x - y).abs().sum(-1))


def test_asym_norm_decomposition_and_zero_circulation():
    head = _randomised("asym_norm", 5).double()
    x, y, z = _triples(4000, 5)
    with torch.no_grad():
        torch.testing.assert_close(
            head(x, y), 0.5 * (x - y).abs().sum(-1) + head.potential(x) - head.potential(y)
        )
        forward = head(x, y) + head(y, z) + head(z, x)
        backward = head(y, x) + head(z, y) + head(x, z)
    torch.testing.assert_close(forward, backward)
    assert (forward - backward).abs().max() <= 1e-9


def test_asym_norm_fast_pairwise_equals_direct():
    head = _randomised("asym_norm", 6)
    x = torch.randn(32, DIM, requires_grad=True)
    y = torch.randn(24, DIM, requires_grad=True)
    fast = head.pairwise(x, y)
    direct = head(x.unsqueeze(1), y.unsqueeze(0))
    torch.testing.assert_close(fast, direct, atol=1e-5, rtol=1e-5)
    grads_fast = torch.autograd.grad(fast.sum(), [x, y, head.raw_w])
    grads_direct = torch.autograd.grad(direct.sum(), [x, y, head.raw_w])
    for a, b in zip(grads_fast, grads_direct):
        torch.testing.assert_close(a, b, atol=1e-4, rtol=1e-4)


def _brute_force_union(starts: list[float], ends: list[float]) -> float:
    intervals = sorted((s, e) for s, e in zip(starts, ends) if e > s)
    total, current_start, current_end = 0.0, None, None
    for s, e in intervals:
        if current_end is None or s > current_end:
            if current_end is not None:
                total += current_end - current_start
            current_start, current_end = s, e
        else:
            current_end = max(current_end, e)
    if current_end is not None:
        total += current_end - current_start
    return total


def test_interval_union_against_brute_force():
    g = torch.Generator().manual_seed(7)
    for _ in range(300):
        n = int(torch.randint(1, 7, (1,), generator=g))
        x = torch.randint(-4, 5, (n,), generator=g).double() / 2
        y = torch.randint(-4, 5, (n,), generator=g).double() / 2
        if torch.rand(1, generator=g) < 0.5:
            x, y = x + torch.rand(n, generator=g), y + torch.rand(n, generator=g)
        expected = _brute_force_union(x.tolist(), torch.maximum(x, y).tolist())
        assert float(interval_union_length(x, y)) == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize("sets", [1, 64, 1024, 1025, 3000])
def test_interval_union_one_op_and_column_loop_give_the_same_values(sets, monkeypatch):
    """Small batches without gradients take torch.cummax, the rest the column loop: the same values, ties
    (integer grids) included, with the sort done here or passed in."""
    import quasinav.quasimetrics.iqe as iqe

    g = torch.Generator().manual_seed(sets)
    x, y = (torch.randint(-3, 4, (sets, 8), generator=g).float() + torch.randn(sets, 8, generator=g).round(decimals=1)
            for _ in range(2))
    order = torch.sort(x, dim=-1).indices
    with torch.no_grad():
        default = interval_union_length(x, y), interval_union_length(x, y, order)
        monkeypatch.setattr(iqe, "_CUMMAX_MAX_SETS", 0)
        loop = interval_union_length(x, y), interval_union_length(x, y, order)
        monkeypatch.setattr(iqe, "_CUMMAX_MAX_SETS", 10**9)
        one_op = interval_union_length(x, y), interval_union_length(x, y, order)
    for got in (default, one_op):
        assert all(torch.equal(a, b) for a, b in zip(got, loop))


def test_iqe_hand_cases_and_tie_gradients():
    head = IQEHead(2, components=1, reduction="sum")
    assert float(head(torch.tensor([0.0, 2.0]), torch.tensor([1.0, 3.0]))) == 2.0
    assert float(head(torch.tensor([0.0, 1.0]), torch.tensor([2.0, 3.0]))) == 3.0
    assert float(head(torch.tensor([3.0, 3.0]), torch.tensor([1.0, 0.0]))) == 0.0
    x = torch.tensor([[0.0, 0.0], [1.0, 1.0]], requires_grad=True)
    y = torch.tensor([[1.0, 1.0], [1.0, 2.0]], requires_grad=True)
    head(x, y).sum().backward()
    assert torch.isfinite(x.grad).all() and torch.isfinite(y.grad).all()


def test_iqe_maxmean_and_sum_of_hand_computed_components():
    # component 1: [0, 1] and [2, 3] cover 2; component 2: [0, 5] and the empty [0, 0] cover 5
    x, y = torch.tensor([0.0, 2.0, 0.0, 0.0]), torch.tensor([1.0, 3.0, 5.0, 0.0])
    assert float(IQEHead(4, components=2, reduction="sum")(x, y)) == pytest.approx(7.0)
    head = IQEHead(4, components=2)
    with torch.no_grad():
        head.raw_alpha.fill_(0.0)  # alpha = 1/2: d = 5 / 2 + (2 + 5) / 2 / 2
        assert float(head(x, y)) == pytest.approx(4.25)


def _fit_directed_three_cycle(head, seed: int, steps: int = 600) -> float:
    """RMSE of the best fit to d(i, i+1) = 1, d(i+1, i) = 2 on a 3-cycle."""
    torch.manual_seed(seed)
    z = torch.nn.Parameter(torch.randn(3, head.dim))
    optim = torch.optim.Adam([z, *head.parameters()], lr=0.05)
    pairs = list(itertools.permutations(range(3), 2))
    src, dst = torch.tensor([p[0] for p in pairs]), torch.tensor([p[1] for p in pairs])
    target = torch.tensor([1.0 if (j - i) % 3 == 1 else 2.0 for i, j in pairs])
    for _ in range(steps):
        loss = (head(z[src], z[dst]) - target).pow(2).mean()
        optim.zero_grad()
        loss.backward()
        optim.step()
    with torch.no_grad():
        return float((head(z[src], z[dst]) - target).pow(2).mean().sqrt())


def test_directed_three_cycle_representability():
    iqe = min(_fit_directed_three_cycle(IQEHead(DIM, components=4), s) for s in range(3))
    asym = min(_fit_directed_three_cycle(AsymmetricNormHead(DIM), s) for s in range(3))
    assert iqe < 0.1
    # circulation bound: any d_H fit has RMSE >= 0.5; the optimiser gets close to it.
    assert 0.5 - 1e-3 <= asym <= 0.55


def test_head_constructor_validation():
    with pytest.raises(ValueError, match="components=3"):
        IQEHead(16, components=3)
    with pytest.raises(ValueError, match="reduction"):
        IQEHead(16, reduction="min")
    with pytest.raises(ValueError, match="init_w"):
        AsymmetricNormHead(4, init_w=1.0)
    with pytest.raises(ValueError, match="same dim|share one dim"):
        SumHead(AsymmetricNormHead(4), IQEHead(8))
    with pytest.raises(ValueError, match="dim"):
        AsymmetricNormHead(0)


def test_state_action_embedding_and_dynamics_term():
    torch.manual_seed(0)
    embedding = StateActionEmbedding(3, 2, DIM, hidden=(8,))
    obs, act = torch.randn(6, 3), torch.randn(6, 2)
    torch.testing.assert_close(embedding(obs, act), embedding.embed_state(obs))
    # w = 0.8: d(0 -> 1) = 0.2, d(1 -> 0) = 0.8, so the pair costs (0.2^2 + 0.8^2) / 2 = 0.34; the equal pair 0
    head = AsymmetricNormHead(1, init_w=0.8)
    a, b = torch.tensor([[0.0], [2.0]]), torch.tensor([[1.0], [2.0]])
    assert float(latent_dynamics_loss(head, a, b).detach()) == pytest.approx((0.34 + 0.0) / 2)


if __name__ == "__main__":
    pytest.main([__file__])
