"""Radar-and-home simulator: people, pets, rooms, a detection-level IWR6843ISK model, robot."""
