"""One seeded random stream per phenomenon, as the sensor noise has its own (``SeedSequence([seed, frame, camera])``).

A stream is ``SeedSequence([seed, tag, *keys])``: ``tag`` names the phenomenon (a large constant,
so no stream coincides with a noise stream of a real frame number), ``keys`` e.g. the frame and the
camera. So a phenomenon switched on or off never changes another one's random numbers.
"""

from __future__ import annotations

import numpy as np

__all__ = ["STREAM_TAGS", "stream"]

STREAM_TAGS: dict[str, int] = {
    name: 7_340_000 + index
    for index, name in enumerate(
        (
            "auto_exposure",
            "illumination",
            "flicker",
            "stereo_desync",
            "frame_drops",
            "stamp_jitter",
            "scene_change",
            "camera_pattern",
            "movers",
            "head_fixed",
        )
    )
}


def stream(seed: int, phenomenon: str, *keys: int) -> np.random.Generator:
    """The generator of ``phenomenon``'s stream for ``seed`` and ``keys`` (deterministic)."""
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence([int(seed), STREAM_TAGS[phenomenon], *(int(k) for k in keys)])))
