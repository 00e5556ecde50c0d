"""Toy CMDP: slow validation of CPO + tightening and fast layout checks."""

import statistics

import pytest
import torch

import quasinav.safe.dual as dual
from quasinav.safe import NoTightening, PITightening
from quasinav.validation.toy_cmdp import make_actor, run_toy_cmdp, sample_toy_batch

DELTA, ITERS, LATE, SEEDS = 0.1, 100, 30, (0, 1, 2)


def _runs(make_tightener, horizon=1):
    n_samples = 200 if horizon == 1 else 400
    return [
        run_toy_cmdp(make_tightener(), seed=s, iterations=ITERS, n_samples=n_samples, horizon=horizon) for s in SEEDS
    ]


def _problems(none_runs, pi_runs):
    """The acceptance criteria; returns the list of those that fail (empty = all hold)."""
    problems = []
    final_none = statistics.median(r.true_rate[-1] for r in none_runs)
    if abs(final_none - DELTA) > 0.02:
        problems.append(f"plain CPO median final rate {final_none:.3f} not within 0.02 of the limit")
    freq_none = statistics.mean(r.violation_frequency(DELTA, LATE) for r in none_runs)
    if freq_none < 0.2:
        problems.append(f"plain CPO violates in only {freq_none:.2f} of late iterations (not on the limit)")
    freq_pi = statistics.mean(r.violation_frequency(DELTA, LATE) for r in pi_runs)
    if freq_pi > 0.1:
        problems.append(f"pi-tightened CPO violates in {freq_pi:.2f} > 0.1 of late iterations")
    for name, runs in (("none", none_runs), ("pi", pi_runs)):
        ret = statistics.median(r.expected_return[-1] for r in runs)
        if ret < -1.25:  # the constrained optimum is about -1.0
            problems.append(f"{name}: median final return {ret:.3f} < -1.25")
    return problems


@pytest.mark.slow
def test_toy_cmdp_constraint(monkeypatch):
    torch.set_num_threads(1)
    none_runs, pi_runs = _runs(lambda: NoTightening(DELTA)), _runs(lambda: PITightening(DELTA))
    assert _problems(none_runs, pi_runs) == []
    # regression guard: the omnisafe/safepo dual (r with the wrong sign) must fail a criterion
    correct = dual.solve_cpo_dual
    monkeypatch.setattr(dual, "solve_cpo_dual", lambda q, r, s, c, kl: correct(q, -r, s, c, kl))
    flipped_none, flipped_pi = _runs(lambda: NoTightening(DELTA)), _runs(lambda: PITightening(DELTA))
    assert _problems(flipped_none, flipped_pi) != []


@pytest.mark.slow
def test_toy_cmdp_multi_step_episodes():
    """10-step episodes, GAE advantages: the per-step-rate units (c = rho - d, no rescaling) still hold."""
    torch.set_num_threads(1)
    none_runs = _runs(lambda: NoTightening(DELTA), horizon=10)
    pi_runs = _runs(lambda: PITightening(DELTA), horizon=10)
    assert _problems(none_runs, pi_runs) == []


def test_toy_batch_layout():
    torch.manual_seed(0)
    td = sample_toy_batch(make_actor(1, 2), n_samples=40, horizon=4)
    assert td.batch_size == torch.Size([10, 4])
    assert td["next", "done"][..., 0].tolist() == [[False, False, False, True]] * 10
    assert torch.equal(td["next", "unsafe"], (td["action"][..., :1] > 1).float())
    with pytest.raises(ValueError, match="horizon"):
        sample_toy_batch(make_actor(1, 2), n_samples=3, horizon=4)


def test_toy_run_is_deterministic():
    a = run_toy_cmdp(PITightening(DELTA), seed=3, iterations=4, n_samples=60, horizon=3)
    b = run_toy_cmdp(PITightening(DELTA), seed=3, iterations=4, n_samples=60, horizon=3)
    assert a == b and len(a.true_rate) == 4
