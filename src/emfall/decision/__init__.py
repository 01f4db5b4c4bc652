"""State abstraction, deterministic safety policy, optional LLM policy (planned)."""
