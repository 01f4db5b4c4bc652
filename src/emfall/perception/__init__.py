"""Clustering, EKF tracking, ego-motion compensation, ghost and non-human filters (planned)."""
