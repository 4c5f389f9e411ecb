"""Manoeuvres layer: steering inputs, the swept and stepped sine, and the FRF estimator."""
