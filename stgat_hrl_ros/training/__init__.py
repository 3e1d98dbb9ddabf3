"""Training of the hierarchical policies: gymnasium wrappers for the controller level,
the planner level and the flat ablation, built on sim/ + the core.pipeline stages; the off-policy
loop (demonstration-initialised SAC / WCSAC), fixed-seed evaluation, resumable checkpoints, CSV
logs, learning-curve PNGs and exported weights + manifests."""
