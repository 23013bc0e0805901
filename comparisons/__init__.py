"""Noise and bias of each realtime approximation, measured against the ground truth."""
