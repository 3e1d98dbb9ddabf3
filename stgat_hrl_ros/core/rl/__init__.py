"""Reinforcement learning: SAC, WCSAC (eq. 10), replay buffer, rewards (eqs. 11, 12)."""
