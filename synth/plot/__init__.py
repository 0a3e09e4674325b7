"""Figures of a design and of a run (matplotlib, rendered in memory without pyplot)."""
