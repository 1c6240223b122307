"""saccade_core: what every saccade package shares, in pure Python (numpy, no ROS).

* :mod:`saccade_core.head`: the :class:`~saccade_core.head.Head` seam between the algorithms and a
  pan-tilt stereo head (states, limits, stereo pairs, the errors a head raises);
* :mod:`saccade_core.pixels`: image <-> centred pixel coordinates, the one place they convert;
* :mod:`saccade_core.atomic`: atomic file replacement for sample sets and models;
* :mod:`saccade_core.pairing`: left and right images paired by their stamps (the live head, the observer, bags);
* :mod:`saccade_core.validation`: the boundary checks (finite numbers, arrays of a shape) with messages that quote the value;
* :mod:`saccade_core.config_paths`: where the workspace's ``config/`` is, and the files parameters name (``package://``);
* :mod:`saccade_core.pty_links`: the default PTU pty link of each ROS namespace (a simulated head's sim and driver meet there);
* :mod:`saccade_core.units`: degrees <-> radians and focal length <-> pixels per degree, the one place angles change units;
* :mod:`saccade_core.saccade_record`: one executed saccade (:class:`~saccade_core.saccade_record.SaccadeRecord`), as
  sample sets store it and ``Saccade`` messages carry it.
* :mod:`saccade_core.urdf`: the root of a URDF text, read once for the robot description and the joint limits.

Every other package imports these from here; this one imports none of them.
"""

__all__: list[str] = [
    "atomic",
    "config_paths",
    "head",
    "pairing",
    "pixels",
    "pty_links",
    "saccade_record",
    "units",
    "urdf",
    "validation",
]
