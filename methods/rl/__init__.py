"""Reinforcement-learning upper levels shared by the methods (A2C-GNN; SAC later)."""
