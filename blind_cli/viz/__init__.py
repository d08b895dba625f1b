"""Pictures (PNG through matplotlib Agg, and an offline HTML trajectory view)."""
