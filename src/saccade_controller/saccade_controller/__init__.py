"""Saccade control from the learned forward model: minimum search, verified centring, life-long learning.

Submodules imported on demand (so ``import saccade_controller`` stays light): ``centring`` (verified
centring saccades against the ``Head`` seam), ``lifelong`` (sec. 7 prototype updates),
``direct_inverse`` (the one-sample-per-saccade baseline learner), ``windows`` and ``distinctiveness`` (the
re-detection's windows and the bound it judges them by).
"""

from saccade_controller.baselines import GeometricBaseline, pinhole_target
from saccade_controller.objective import CentringObjective, ForwardPredictor, centring_error
from saccade_controller.search import (
    RELATIVE_RESOLUTION,
    MinimumSearchResult,
    SearchHistory,
    SearchStatus,
    SearchStep,
    minimum_search,
    minimum_search_loop,
)

__all__: list[str] = [
    "CentringObjective",
    "ForwardPredictor",
    "GeometricBaseline",
    "MinimumSearchResult",
    "RELATIVE_RESOLUTION",
    "SearchHistory",
    "SearchStatus",
    "SearchStep",
    "baselines",
    "centring",
    "centring_error",
    "controller_node",
    "direct_inverse",
    "distinctiveness",
    "lifelong",
    "minimum_search",
    "minimum_search_loop",
    "objective",
    "pinhole_target",
    "planning",
    "redetection",
    "search",
    "targets",
    "windows",
]
