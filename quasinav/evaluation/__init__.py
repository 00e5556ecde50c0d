"""Evaluation: held-out episodes (:mod:`~quasinav.evaluation.held_out`), episode metrics and every figure."""
