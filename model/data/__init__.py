"""Training data: the synthetic grasp engine and the ObMan loader."""
