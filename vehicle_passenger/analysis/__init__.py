"""Figures and replay analysis (matplotlib, Agg)."""
