"""Conjugate gradient and the Fisher-vector product (Schulman et al., 2015, TRPO Appendix C;
Achiam et al., 2017, Appendix 10.2).

Example:
    >>> import torch
    >>> H = torch.tensor([[4.0, 1.0], [1.0, 3.0]])
    >>> x, info = conjugate_gradient(lambda v: H @ v, torch.tensor([1.0, 2.0]), iters=2)
    >>> torch.allclose(H @ x, torch.tensor([1.0, 2.0])), info.iterations
    (True, 2)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import torch

__all__ = ["CGInfo", "conjugate_gradient", "flat_grad", "make_fvp"]


@dataclass(frozen=True)
class CGInfo:
    """CG diagnostics: iterations run and the final (recursive) residual, absolute and relative."""

    iterations: int
    residual: float
    relative_residual: float


def conjugate_gradient(
    avp: Callable[[torch.Tensor], torch.Tensor],
    b: torch.Tensor,
    iters: int = 10,
    tol: float = 1e-10,
) -> tuple[torch.Tensor, CGInfo]:
    """Approximately solve ``A x = b`` for symmetric positive definite ``A`` given by ``avp(v) = A v``.

    Starts at ``x = 0`` and stops after ``iters`` iterations, when ``r^T r < tol``, or when the
    curvature ``p^T A p`` is not positive and finite (then the current ``x`` is returned).
    ``b = 0`` returns ``x = 0`` without dividing by zero.
    """
    if iters < 1:
        raise ValueError(f"iters must be >= 1, got {iters!r}")
    x = torch.zeros_like(b)
    r = b.clone()
    p = b.clone()
    rr = torch.dot(r, r)
    done = 0
    for _ in range(iters):
        if rr < tol:
            break
        ap = avp(p)
        pap = torch.dot(p, ap)
        if not (torch.isfinite(pap) and pap > 0):
            break
        alpha = rr / pap
        x = x + alpha * p
        r = r - alpha * ap
        rr_new = torch.dot(r, r)
        p = r + (rr_new / rr) * p
        rr = rr_new
        done += 1
    b_norm = float(torch.linalg.vector_norm(b))
    res = math.sqrt(max(float(rr), 0.0))
    return x, CGInfo(iterations=done, residual=res, relative_residual=res / b_norm if b_norm > 0 else 0.0)


def flat_grad(
    y: torch.Tensor, params: Sequence[torch.Tensor], *, retain_graph: bool = False, create_graph: bool = False
) -> torch.Tensor:
    """Gradient of the scalar ``y`` w.r.t. ``params`` as one flat vector (zeros for unused params)."""
    grads = torch.autograd.grad(
        y, list(params), retain_graph=retain_graph or create_graph, create_graph=create_graph, materialize_grads=True
    )
    return torch.cat([g.reshape(-1) for g in grads])


def make_fvp(
    kl: torch.Tensor, params: Sequence[torch.Tensor], damping: float = 0.1
) -> Callable[[torch.Tensor], torch.Tensor]:
    """Fisher-vector product ``v -> (d^2 kl / d theta^2) v + damping v`` by double backward.

    ``kl`` is the batch-mean ``KL(pi_old || pi_theta)`` at ``theta = theta_k``; one ``create_graph``
    gradient of it is built once and reused by every product.

    Example:
        >>> import torch
        >>> mu = torch.zeros(2, requires_grad=True)
        >>> kl = 0.5 * (mu ** 2).sum()  # KL of unit Gaussians, Fisher = I
        >>> make_fvp(kl, [mu], damping=0.1)(torch.ones(2))
        tensor([1.1000, 1.1000])
    """
    if not (math.isfinite(damping) and damping >= 0):
        raise ValueError(f"damping must be finite and >= 0, got {damping!r}")
    params = list(params)
    grad_kl = flat_grad(kl, params, create_graph=True)

    def fvp(v: torch.Tensor) -> torch.Tensor:
        hv = flat_grad(torch.dot(grad_kl, v), params, retain_graph=True)
        return hv + damping * v

    return fvp
