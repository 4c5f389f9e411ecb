"""Inputs layer: the vehicle dataclasses, the vehicle-file schema, presets and validation."""
