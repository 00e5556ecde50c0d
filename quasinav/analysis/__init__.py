"""Results analysis: aggregation of runs into tables, confidence intervals and markdown reports."""
