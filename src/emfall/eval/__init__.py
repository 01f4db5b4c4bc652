"""Metrics, split protocols, experiments and reports (planned)."""
