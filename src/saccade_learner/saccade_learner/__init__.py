"""Learning the forward model of feature motion: SIFT motion vectors, exploration, prototypes, locally weighted regression.

Submodules (imported on demand, so ``import saccade_learner`` stays light): ``matching`` (SIFT motion vectors), ``samples`` (crash-safe sample sets),
``exploration`` (eqs. 4-5), ``prototypes`` (K-means), ``forward_model`` (LWR, eqs. 6-10). The head seam
and the pixel conventions live in ``saccade_core``.
"""

__all__: list[str] = ["exploration", "forward_model", "matching", "prototypes", "samples"]
