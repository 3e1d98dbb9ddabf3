"""Planning (paper III-B): Frenet trajectory generator, rule-based planner, SAC planner (eqs. 5, 7, 8)."""
