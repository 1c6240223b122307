#!/usr/bin/env python3
"""Fill numba's on-disk cache with every compiled kernel the tests run, in one process.

A fresh clone has no cache: each pytest worker and each node or experiment process that is first
to need a kernel compiles it (tens of seconds each, the same work several times over). The set-up
(``tools/setup.sh``) runs this script from the source tree beside the colcon build, and the test
runner (``tools/run_tests.sh``) again beside the linters (seconds when the cache is up to date) and
waits for it before the first pytest run, so every later process loads the kernels from the cache
(about a second).

Each model kind (the paper's prototypes with every local model, with and without a head geometry)
is fitted on a small synthetic head's motion vectors, predicted for a grid of candidate states and
planned for once by the compiled search: the code paths a centring request takes.
"""

from __future__ import annotations

import pathlib
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "model"))

from motion_model import synthetic_samples  # noqa: E402

from saccade_controller.planning import ModelPlanner  # noqa: E402
from saccade_model.fast_predict import FeaturePredictor  # noqa: E402
from saccade_model.forward_model import ForwardModel  # noqa: E402


def main() -> int:
    started = time.monotonic()
    inputs, outputs, _, _ = synthetic_samples(60, 40, random_state=0)
    kinds = [("none", local) for local in ("average", "affine", "linear")] + [("fit", "average")]
    for geometry, local in kinds:
        model = ForwardModel(n_prototypes=400, n_neighbours=16, geometry=geometry, local_model=local, random_state=0).fit(inputs, outputs)
        for n_candidates in (None, 16):
            FeaturePredictor(model, inputs[0, :2], inputs[0, 4:6], inputs[0, 6:8], n_candidates=n_candidates).predict(inputs[:32, 2:4])
        ModelPlanner(model).warm_up()
    print(f"warm_kernels: numba's cache filled in {time.monotonic() - started:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
