"""Figures: the only place matplotlib is imported."""
