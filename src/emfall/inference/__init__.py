"""Per-frame features, MLP drop detector, three-stage rule, online FallDetector (planned)."""
