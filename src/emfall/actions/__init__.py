"""Alert sinks and robot command adapters (planned)."""
