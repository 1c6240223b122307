"""The learned model of how image features move when the gaze shifts (paper secs. 3, 4.1; eqs. 6-10). Pure: no ROS.

Public modules, imported on demand (so ``import saccade_model`` stays light):

* :mod:`~saccade_model.matching`: SIFT features and the mutual-best motion vectors of a saccade;
* :mod:`~saccade_model.consensus`: which motion vectors a saccade explains (moving things, parts fixed to the
  head and false matches are not), and :mod:`~saccade_model.guided`, the second look for the rest where each
  saccade's geometry says the partners are;
* :mod:`~saccade_model.samples`: crash-safe sample sets (append-only, CRC-framed) and
  :mod:`~saccade_model.salvage`, which copies every intact saccade of a damaged one;
* :mod:`~saccade_model.gain`: image motion per degree of gaze, from the motion vectors;
* :mod:`~saccade_model.prototypes`: K-means prototypes in the joint input-output space;
* :mod:`~saccade_model.head_geometry`: the head's geometry fitted to the motion vectors (no calibration),
  its arithmetic compiled in :mod:`~saccade_model.geometry_kernel`;
* :mod:`~saccade_model.forward_model`: the locally weighted forward model, its compiled one-feature
  predictor in :mod:`~saccade_model.fast_predict`;
* :mod:`~saccade_model.training`: a fit with a held-out check;
* :mod:`~saccade_model.visualize`: motion vectors drawn on images (debug images).

Other packages import only the names these modules list in their ``__all__``
(``tests/test_architecture.py`` checks it).
"""

__all__: list[str] = [
    "consensus",
    "fast_predict",
    "forward_model",
    "gain",
    "geometry_kernel",
    "guided",
    "head_geometry",
    "local_regression",
    "matching",
    "model_files",
    "model_selection",
    "prototypes",
    "salvage",
    "samples",
    "training",
    "visualize",
]
