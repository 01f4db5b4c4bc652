"""The paper's comparison methods (planned)."""
