"""Saccade control from the learned forward model: minimum search, verified centring, life-long learning."""

__all__: list[str] = []
