"""The Dreams-style realtime path in Dr.Jit: evaluator, point clouds, splatter, deferred frame."""
