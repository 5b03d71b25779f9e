"""Run the planning stages in order; ``report.json`` and the outputs."""
