"""Training data: the synthetic grasp engine (and, later, the ObMan loader)."""
