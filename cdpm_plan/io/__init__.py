"""Writing and reading plans: CSV tables, plan.json, plan.mcap, and the atomic output folder."""
