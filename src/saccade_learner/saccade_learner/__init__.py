"""Learning by looking: exploratory saccades, the pipelined collection of motion vectors, learning from
bags and from observed streams, and the ``learner`` node. The learned model itself is ``saccade_model``.

Public modules, imported on demand (so ``import saccade_learner`` stays light): ``exploration`` (the
planner, eqs. 4-5), ``explorer`` (the exploration loop against the ``Head`` seam), ``collector`` (SIFT
and matching on worker threads, records in order), ``segmentation`` (saccades in an observed stream),
``bag_views`` and ``bag_learning`` (settled views and saccades of a recorded bag, learning from it).
"""

__all__: list[str] = [
    "bag_learning",
    "bag_views",
    "collector",
    "exploration",
    "explorer",
    "learner_node",
    "observer_ros",
    "segmentation",
]
