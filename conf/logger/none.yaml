# No metrics logging (neither metrics.csv nor wandb): for tests and quick checks. eval.json is still written.
backend: none
