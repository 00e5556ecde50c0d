"""Safe-RL machinery: CPO step, dual solver, constraint tighteners."""
