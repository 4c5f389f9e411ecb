"""Metrics layer: the paper's six handling metrics and their companions from a response."""
