"""The paper's own Table I numbers, as reported (``quasinav.tex``, table ``tab:performance_comparison``), to print
beside ours. They are quoted, not reproduced: the paper's robot, terrains and budget are not ours, and its energy
per metre does not say which metre (ours: per straight-line metre from start to goal), so only orders of
magnitude compare.

>>> PAPER_TABLE1["success_rate"]["quasinav"]["hill"]
93.2
>>> PAPER_TABLE2["no_tightening"]["violation_rate"]
4.2
"""

from __future__ import annotations

__all__ = ["PAPER_TABLE1", "PAPER_NAMES", "PAPER_TABLE2"]

_SCENARIOS = ("undulating", "hill", "directional")
# the paper's method names for our algorithms (ours re-implement or approximate theirs: see the README)
PAPER_NAMES = {"quasinav": "QuasiNav", "qrl": "QRL", "terp_style": "TERP", "htron_style": "HTRON",
               "ganav_style": "GANav"}
_REPORTED = {  # metric key of eval.json -> method -> (undulating, hill, directional), in the units of our table
    "success_rate": {"quasinav": (94.0, 93.2, 92.5), "qrl": (90.5, 88.4, 89.0), "terp_style": (89.0, 87.5, 88.2),
                     "htron_style": (86.2, 84.5, 85.3), "ganav_style": (85.0, 83.5, 84.0)},
    "energy_per_straight_m": {"quasinav": (140.0, 145.2, 142.6), "qrl": (150.5, 155.0, 152.0),
                              "terp_style": (155.0, 159.5, 157.0), "htron_style": (160.3, 164.5, 162.1),
                              "ganav_style": (145.0, 150.0, 148.0)},
    "violation_rate": {"quasinav": (1.5, 2.0, 2.1), "qrl": (4.0, 3.7, 4.2), "terp_style": (3.0, 3.5, 3.2),
                       "htron_style": (5.2, 4.5, 5.0), "ganav_style": (3.5, 4.0, 3.8)},
}
PAPER_TABLE1 = {metric: {algo: dict(zip(_SCENARIOS, values)) for algo, values in by_algo.items()}
                for metric, by_algo in _REPORTED.items()}

# its Table II (tab:ablation), one row per configuration over all its scenarios, by our ablation names
PAPER_TABLE2 = {ablation: dict(zip(("success_rate", "energy_J_per_m", "violation_rate"), values))
                for ablation, values in {"full": (94.7, 142.6, 2.1), "no_embedding": (85.3, 161.5, 5.7),
                                         "no_tightening": (89.1, 145.3, 4.2)}.items()}
