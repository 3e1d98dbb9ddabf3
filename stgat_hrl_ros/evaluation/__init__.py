"""Evaluation: the seeded episode runner and the records (rates, the paper's collision-free measure, tables)."""
