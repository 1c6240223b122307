"""Learning the forward model of feature motion: SIFT motion vectors, exploration, prototypes, locally weighted regression.

Submodules (imported on demand, so ``import saccade_learner`` stays light): ``head`` (the head seam),
``pixels`` (centred pixels), ``matching`` (SIFT motion vectors), ``samples`` (crash-safe sample sets),
``exploration`` (eqs. 4-5), ``prototypes`` (K-means), ``forward_model`` (LWR, eqs. 6-10).
"""

__all__: list[str] = ["exploration", "forward_model", "head", "matching", "pixels", "prototypes", "samples"]
