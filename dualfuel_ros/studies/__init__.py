"""The report: each section computed from runs, then rendered."""
