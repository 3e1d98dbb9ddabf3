"""Prediction (paper III-A): constant-velocity / constant-turn-rate baselines, ST-GAT (eqs. 2-4), the latent c_t, the training data set."""
