"""Output layer: figures and the study's files and report; computes nothing new."""
