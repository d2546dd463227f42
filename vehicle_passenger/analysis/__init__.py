"""Analysis of recordings and plots (matplotlib, Agg backend)."""
