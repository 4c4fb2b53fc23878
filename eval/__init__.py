"""Evaluation harness: metrics, scenarios, the runner, plots and the ``lc-eval`` CLI."""
