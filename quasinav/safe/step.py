"""The CPO actor update: CG with a Fisher-vector product, the dual, and a safe line search.

``CPOStep`` works with any object that has ``surrogates(td) -> {"surrogate_reward",
"surrogate_cost", "kl"}`` (e.g. :class:`quasinav.objectives.CPOLoss`). The gap ``c`` must be in
the units of ``surrogate_cost``; with per-step rates that is ``c = rho_k - d_k`` (see
:mod:`quasinav.safe.tightening`).

Line search (Achiam et al., 2017, section 6.3 and Appendix 10.2): ``theta_j = theta_k + beta^j x`` is accepted iff
every measured quantity is finite, ``KL <= target_kl``, ``dL_R >= 0`` (not checked in the
recovery cases 0-1) and ``dL_C <= max(-c, 0)`` (not checked for TRPO).
If no trial is accepted the parameters are restored exactly.

Example:
    >>> step = CPOStep(actor.parameters(), target_kl=0.01)  # doctest: +SKIP
    >>> info = step(loss, batch, c=stats.rate_mean - tightening.limit)  # doctest: +SKIP
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import asdict, dataclass

import torch
from tensordict import TensorDictBase

from .cg import conjugate_gradient, flat_grad, make_fvp
from .dual import DIRECTIONS, SKIP, step_coefficients

__all__ = ["CPOStep", "CPOStepInfo"]

_NAN = float("nan")


@dataclass
class CPOStepInfo:
    """Diagnostics of one actor step (all plain floats/ints/bools, ready for a logger).

    ``case`` is the CPO case (-1: skipped, no step tried); ``backtracks`` the number of rejected
    trials (``backtrack_iters`` on failure); ``kl``, ``delta_reward``, ``delta_cost`` are measured
    at the accepted point (0 if none); ``predicted_delta_cost`` is ``b^T x`` at that point.
    """

    case: int
    lam: float
    nu: float
    q: float
    r: float
    s: float
    A: float
    B: float
    c: float
    cg_iterations: int
    cg_residual: float
    accepted: bool
    backtracks: int
    step_fraction: float
    kl: float
    delta_reward: float
    delta_cost: float
    predicted_delta_cost: float
    step_norm: float

    def to_dict(self) -> dict[str, float | int | bool]:
        return asdict(self)


class CPOStep:
    """One CPO (or TRPO/PCPO) actor update on a batch.

    Args:
        params: the actor parameters to move (the FVP covers exactly these).
        target_kl: trust-region radius ``delta_KL`` > 0.
        cg_iters, cg_damping, cg_tol: conjugate-gradient settings (damping is added to the FVP).
        fvp_subsample: the Fisher-vector products use every ``fvp_subsample``-th sample of the batch (1: all).
            The curvature is an average over states, so a strided subset estimates it at a fraction of the cost;
            the gradients, the dual and the line search still use the whole batch. (OpenAI Baselines' TRPO
            uses every 5th sample the same way.)
        backtrack_coeff: line-search factor ``beta`` in (0, 1); ``backtrack_iters``: trials ``J``.
        direction: ``"cpo"``, ``"trpo"`` (constraint ignored) or ``"pcpo"``.
    """

    def __init__(
        self,
        params: Iterable[torch.Tensor],
        *,
        target_kl: float = 0.01,
        cg_iters: int = 10,
        cg_damping: float = 0.1,
        cg_tol: float = 1e-10,
        backtrack_coeff: float = 0.8,
        backtrack_iters: int = 15,
        direction: str = "cpo",
        fvp_subsample: int = 1,
    ):
        self.params = [p for p in params if p.requires_grad]
        if not self.params:
            raise ValueError("params is empty (or none requires grad)")
        if not (math.isfinite(target_kl) and target_kl > 0):
            raise ValueError(f"target_kl must be a finite positive number, got {target_kl!r}")
        if not 0 < backtrack_coeff < 1:
            raise ValueError(f"backtrack_coeff must be in (0, 1), got {backtrack_coeff!r}")
        if backtrack_iters < 1 or cg_iters < 1:
            raise ValueError(f"backtrack_iters and cg_iters must be >= 1, got {backtrack_iters!r}, {cg_iters!r}")
        if isinstance(fvp_subsample, bool) or int(fvp_subsample) != fvp_subsample or fvp_subsample < 1:
            raise ValueError(f"fvp_subsample must be an integer >= 1, got {fvp_subsample!r}")
        if direction not in DIRECTIONS:
            raise ValueError(f"direction must be one of {DIRECTIONS}, got {direction!r}")
        self.target_kl = float(target_kl)
        self.cg_iters, self.cg_damping, self.cg_tol = int(cg_iters), float(cg_damping), float(cg_tol)
        self.backtrack_coeff, self.backtrack_iters = float(backtrack_coeff), int(backtrack_iters)
        self.direction = direction
        self.fvp_subsample = int(fvp_subsample)

    def _flat_params(self) -> torch.Tensor:
        return torch.cat([p.detach().reshape(-1) for p in self.params])

    @torch.no_grad()
    def _set_flat(self, flat: torch.Tensor) -> None:
        i = 0
        for p in self.params:
            n = p.numel()
            p.copy_(flat[i : i + n].view_as(p))
            i += n

    def _fvp_kl(self, loss_module, tensordict: TensorDictBase, kl: torch.Tensor) -> torch.Tensor:
        """The batch-mean KL whose Hessian the FVP takes: ``kl`` itself, or over the strided subsample."""
        if self.fvp_subsample == 1 or tensordict.numel() < 2 * self.fvp_subsample:
            return kl
        return loss_module.surrogates(tensordict.reshape(-1)[:: self.fvp_subsample])["kl"]

    def __call__(self, loss_module, tensordict: TensorDictBase, c: float) -> CPOStepInfo:
        c = float(c)
        if not math.isfinite(c):
            raise ValueError(f"c must be finite, got {c!r}")
        out = loss_module.surrogates(tensordict)
        reward0, cost0 = float(out["surrogate_reward"].detach()), float(out["surrogate_cost"].detach())
        g = flat_grad(out["surrogate_reward"], self.params, retain_graph=True)
        b = flat_grad(out["surrogate_cost"], self.params, retain_graph=True)
        fvp = make_fvp(self._fvp_kl(loss_module, tensordict, out["kl"]), self.params, self.cg_damping)
        hinv_g, info_g = conjugate_gradient(fvp, g, self.cg_iters, self.cg_tol)
        hinv_b, info_b = conjugate_gradient(fvp, b, self.cg_iters, self.cg_tol)
        h_hinv_g, h_hinv_b = fvp(hinv_g), fvp(hinv_b)
        # q, r, s from the approximate CG solutions (reference section 1.6)
        q, r, s = (float(torch.dot(u, v)) for u, v in ((hinv_g, h_hinv_g), (hinv_b, h_hinv_g), (hinv_b, h_hinv_b)))
        base = dict(
            q=q,
            r=r,
            s=s,
            c=c,
            cg_iterations=max(info_g.iterations, info_b.iterations),
            cg_residual=max(info_g.relative_residual, info_b.relative_residual),
        )
        if not all(math.isfinite(v) for v in (q, r, s, reward0, cost0)):
            return CPOStepInfo(case=SKIP, lam=_NAN, nu=_NAN, A=_NAN, B=_NAN, **base, **_no_step(0))
        coefs = step_coefficients(self.direction, q, r, s, c, self.target_kl)
        dual = coefs.dual
        base.update(case=dual.case, lam=dual.lam, nu=dual.nu, A=dual.A, B=dual.B)
        x = coefs.coef_g * hinv_g - coefs.coef_b * hinv_b
        if (coefs.coef_g == 0 and coefs.coef_b == 0) or not bool(torch.isfinite(x).all()):
            return CPOStepInfo(**base, **_no_step(0))
        check_reward = self.direction == "trpo" or dual.case not in (0, 1)
        check_cost = self.direction != "trpo"
        cost_slack = max(-c, 0.0)
        b_dot_x = float(torch.dot(b, x))
        theta0 = [p.detach().clone() for p in self.params]
        flat0 = self._flat_params()
        for j in range(self.backtrack_iters):
            frac = self.backtrack_coeff**j
            self._set_flat(flat0 + frac * x)
            with torch.no_grad():
                trial = loss_module.surrogates(tensordict)
            kl = float(trial["kl"])
            d_reward = float(trial["surrogate_reward"]) - reward0
            d_cost = float(trial["surrogate_cost"]) - cost0
            ok = (
                all(math.isfinite(v) for v in (kl, d_reward, d_cost))
                and kl <= self.target_kl
                and (not check_reward or d_reward >= 0)
                and (not check_cost or d_cost <= cost_slack)
            )
            if ok:
                return CPOStepInfo(
                    **base,
                    accepted=True,
                    backtracks=j,
                    step_fraction=frac,
                    kl=kl,
                    delta_reward=d_reward,
                    delta_cost=d_cost,
                    predicted_delta_cost=frac * b_dot_x,
                    step_norm=frac * float(torch.linalg.vector_norm(x)),
                )
        with torch.no_grad():
            for p, p0 in zip(self.params, theta0):
                p.copy_(p0)
        return CPOStepInfo(**base, **_no_step(self.backtrack_iters))


def _no_step(backtracks: int) -> dict:
    return dict(
        accepted=False,
        backtracks=backtracks,
        step_fraction=0.0,
        kl=0.0,
        delta_reward=0.0,
        delta_cost=0.0,
        predicted_delta_cost=0.0,
        step_norm=0.0,
    )
