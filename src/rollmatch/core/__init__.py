"""Leaf layer: result containers, errors, polynomial helpers and file I/O; no physics.

Everything else in rollmatch may import from here; nothing here imports another layer.
"""
