"""Heavy-tailed action distribution: a Student-t pushed through tanh onto the action box.

:class:`TanhStudentT` is the policy distribution of the HTRON-style baseline
(:mod:`quasinav.agent.algorithms.htron_style`). It takes the same ``loc``/``scale`` as torchrl's
``TanhNormal`` and maps a pre-tanh value ``x`` the same way, ``a = low + (high - low) (tanh(x) + 1) / 2``, so
its deterministic action (``tanh(loc)`` mapped) is exactly what
:class:`~quasinav.agent.modules.DeterministicAction` computes.

Heavy tails saturate tanh: a Cauchy sample lands beyond ``|x| = 9`` (where ``tanh`` rounds to 1 in float32
and cannot be inverted) a few percent of the time, so the log-density of a stored action is not recoverable
there. ``TanhNormal`` clamps such samples and scores the clamped action with the density at the clamp point,
which is not the probability of having drawn it. Here the pre-tanh sample is *censored* at ``|x| = clip``
instead: the action's law is a density on an open interval plus two atoms at the ends holding the Student-t's
tail masses beyond ``x_edge`` (a few float epsilons inside ``clip``: where a stored action can no longer be
told from a censored one), and :meth:`TanhStudentT.log_prob` returns the log-density inside and the log tail
mass on an atom (a density with respect to Lebesgue plus counting measure: a valid score for REINFORCE).
The tail masses are closed-form for ``df`` 1 (Cauchy) and 2, the two tail indices offered.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import distributions as D
from torch.distributions import constraints

__all__ = ["TanhStudentT", "TAIL_DFS"]

TAIL_DFS = (1.0, 2.0)  # Student-t degrees of freedom with a closed-form tail mass: Cauchy and df = 2


def _log_survival(z: torch.Tensor, df: float) -> torch.Tensor:
    """``log P(T > z)`` of a standard Student-t with ``df`` 1 or 2, without cancellation in either tail."""
    if df == 1.0:  # P(T > z) = 1/2 - atan(z)/pi = atan2(1, z)/pi
        return torch.log(torch.atan2(torch.ones_like(z), z)) - math.log(math.pi)
    r = torch.sqrt(2 + z * z)  # df = 2: P(T > z) = (1 - z/r)/2 = 1 / (r (r + z)) for z >= 0
    upper = -torch.log(r) - torch.log(r + z.clamp_min(0))
    lower = torch.log(r - z.clamp_max(0)) - torch.log(2 * r)
    return torch.where(z >= 0, upper, lower)


class TanhStudentT(D.Distribution):
    """Student-t(``df``, ``loc``, ``scale``) per action dimension, censored at ``|x| = clip`` and mapped by
    ``tanh`` and the affine map onto ``[low, high]``; independent dimensions (event dim = the last).

    Args:
        loc, scale: the pre-tanh location and scale (as for ``TanhNormal``), shape ``[..., A]``.
        low, high: the action bounds (``A`` or broadcastable).
        df: degrees of freedom, one of :data:`TAIL_DFS` (1: Cauchy, the heaviest).
        clip: where the pre-tanh sample is censored (``tanh(4)`` is 0.03% of the range inside the bound).

    ``sample`` draws without a pathwise gradient (``has_rsample = False``: REINFORCE needs only the score);
    ``deterministic_sample`` is ``loc`` mapped (the distribution's median when ``|loc| < clip``).

    Example:
        >>> d = TanhStudentT(torch.zeros(3, 2), torch.ones(3, 2), low=torch.tensor([0.0, -1.0]),
        ...                  high=torch.tensor([1.0, 1.0]))
        >>> a = d.sample()
        >>> a.shape, d.log_prob(a).shape, bool(((a >= d.low) & (a <= d.high)).all())
        (torch.Size([3, 2]), torch.Size([3]), True)
        >>> d.deterministic_sample[0].tolist()
        [0.5, 0.0]
    """

    arg_constraints = {"loc": constraints.real, "scale": constraints.positive}
    has_rsample = False
    ATOM_ULPS = 8  # stored actions this many machine epsilons (in tanh units) from tanh(clip) are the atom

    def __init__(self, loc: torch.Tensor, scale: torch.Tensor, low=-1.0, high=1.0, df: float = 1.0,
                 clip: float = 4.0, validate_args: bool = False):
        if float(df) not in TAIL_DFS:
            raise ValueError(f"TanhStudentT df must be one of {TAIL_DFS} (closed-form tail mass), got {df!r}")
        if not clip > 0:
            raise ValueError(f"TanhStudentT clip must be > 0, got {clip!r}")
        self.loc, self.scale = torch.broadcast_tensors(loc, scale)
        self.low = torch.as_tensor(low, dtype=loc.dtype, device=loc.device)
        self.high = torch.as_tensor(high, dtype=loc.dtype, device=loc.device)
        self.span = self.high - self.low
        self.df, self.clip = float(df), float(clip)
        # the atoms start where a stored action can no longer be told from the censored one: ATOM_ULPS machine
        # epsilons (of the action's dtype, in tanh units) inside tanh(clip); their masses are the tails beyond
        self.edge = math.tanh(self.clip) - self.ATOM_ULPS * torch.finfo(loc.dtype).eps
        self.x_edge = math.atanh(self.edge)
        self.base = D.StudentT(self.df, self.loc, self.scale, validate_args=False)
        super().__init__(self.loc.shape[:-1], self.loc.shape[-1:], validate_args=validate_args)

    @property
    def support(self):
        return constraints.independent(constraints.interval(self.low, self.high), 1)

    def _squash(self, x: torch.Tensor) -> torch.Tensor:
        return self.low + self.span * (torch.tanh(x) + 1) / 2

    @property
    def deterministic_sample(self) -> torch.Tensor:
        """``low + (high - low) (tanh(loc) + 1) / 2``: :class:`~quasinav.agent.modules.DeterministicAction`'s map."""
        return self._squash(self.loc)

    @torch.no_grad()
    def sample(self, sample_shape: torch.Size | tuple[int, ...] = torch.Size()) -> torch.Tensor:
        return self._squash(self.base.sample(sample_shape).clamp(-self.clip, self.clip))

    def pre_tanh_sample(self, sample_shape: torch.Size | tuple[int, ...] = torch.Size()) -> torch.Tensor:
        """Uncensored Student-t draws (for inspecting the tails)."""
        return self.base.sample(sample_shape)

    def log_prob(self, value: torch.Tensor) -> torch.Tensor:
        """Log-density inside the atoms, log tail mass on them, summed over the action dimensions."""
        if self._validate_args:
            self._validate_sample(value)
        u, lower, upper = self.atoms(value)
        x = torch.atanh(u.clamp(-self.edge, self.edge))
        # da/dx = span/2 * (1 - tanh(x)^2), with log(1 - tanh(x)^2) = 2 (log 2 - x - softplus(-2x))
        log_jacobian = torch.log(self.span / 2) + 2 * (math.log(2.0) - x - F.softplus(-2 * x))
        inside = self.base.log_prob(x) - log_jacobian
        log_upper = _log_survival((self.x_edge - self.loc) / self.scale, self.df)
        log_lower = _log_survival((self.x_edge + self.loc) / self.scale, self.df)
        return torch.where(upper, log_upper, torch.where(lower, log_lower, inside)).sum(-1)

    def atoms(self, value: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """``tanh(x)`` of each action coordinate and where it is the lower or the upper atom."""
        u = 2 * (value - self.low) / self.span - 1
        return u, u <= -self.edge, u >= self.edge

    def atom_masses(self) -> tuple[torch.Tensor, torch.Tensor]:
        """The probability of each dimension's lower and upper atom (the tails beyond ``-+x_edge``)."""
        return (_log_survival((self.x_edge + self.loc) / self.scale, self.df).exp(),
                _log_survival((self.x_edge - self.loc) / self.scale, self.df).exp())
