"""Learning the forward model of feature motion: SIFT motion vectors, exploration, prototypes, locally weighted regression."""

__all__: list[str] = []
