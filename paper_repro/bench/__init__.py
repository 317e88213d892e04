"""``python -m paper_repro bench sim|learn|all [--json]``: speed ratios measured side by side in one run."""
