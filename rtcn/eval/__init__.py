"""Cross-robot imitation eval: watch robot A, act with robot B, measure, report."""
