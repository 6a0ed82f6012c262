"""Training with stable-baselines3: one policy shared by all followers, scored against the
paper's consensus law as training goes. Entry point: ``quadform train`` or
``python -m training.train``."""
