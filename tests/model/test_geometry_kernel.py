"""The compiled head geometry (``geometry_kernel``) computes what the vectorised numpy formulas computed, on the
simulator's rigs and on parameter sets far from any rig (lenses beyond the data, tilted axes, rays behind a camera)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from geometry_reference import reference_camera, reference_predict
from truth_vectors import rig_parameters, truth_vectors

from saccade_model import geometry_kernel as kernel
from saccade_model.head_geometry import PARAMETER_NAMES, HeadGeometry
from saccade_sim.rig import load_rig

WIDE = str(Path(__file__).parent.parent / "data" / "rigs" / "wide_baseline_752.yaml")


def _odd_geometry(rng: np.random.Generator, base: np.ndarray) -> HeadGeometry:
    """A geometry far from the simulator's: strong lenses trusted only near the centre, tilted axes, offsets."""
    p = base.copy()
    for side in ("left", "right"):
        for name, scale in (("k1", 0.4), ("k2", 0.2), ("k3", 0.1), ("p1", 0.01), ("p2", 0.01), ("cx", 20.0), ("cy", 20.0)):
            p[PARAMETER_NAMES.index(f"{side}_{name}")] = rng.normal(0.0, scale)
    for name, scale in (
        ("mount_rx", 0.05),
        ("mount_ry", 0.05),
        ("mount_rz", 0.05),
        ("mount_x", 0.5),
        ("mount_y", 0.5),
        ("mount_z", 0.5),
        ("stereo_rx", 0.02),
        ("stereo_ry", 0.02),
        ("stereo_rz", 0.02),
        ("baseline_elevation", 0.05),
        ("tilt_axis_angle", 0.05),
        ("tilt_axis_offset", 1.0),
    ):
        p[PARAMETER_NAMES.index(name)] += rng.normal(0.0, scale)
    signs = rng.choice([-1.0, 1.0], 2)
    return HeadGeometry.from_params(p, float(signs[0]), float(signs[1]), r2_max=rng.uniform(0.05, 0.5, 2))


@pytest.mark.parametrize(("rig", "scene"), [("bumblebee_ptu_d46", "lab_near"), (WIDE, "lab_near")])
def test_the_compiled_prediction_equals_the_numpy_formulas(rig: str, scene: str) -> None:
    a, _ = truth_vectors(rig, scene, 20, seed=4)
    base = rig_parameters(load_rig(rig))
    rng = np.random.default_rng(5)
    models = [HeadGeometry.from_params(base, -1.0, 1.0, r2_max=[4.0, 4.0])] + [_odd_geometry(rng, base) for _ in range(6)]
    wild = a.copy()
    wild[::7, 4:] *= 3.0  # pixels far beyond the data's radius: the lens's linear continuation
    wild[::11, 2:4] += 120.0  # states that put features behind the camera: the depth clamp
    for model in models:
        for inputs in (a, wild):
            for parallax in (True, False):
                ours = model._predict(model.params_, inputs, parallax)
                reference = reference_predict(model, model.params_, inputs, parallax)
                # round-off: 1e-13 px on the rigs; up to 1e-8 relative on the strongest random lens far outside the view
                # (thousands of px), whose undistortion Newton stops on each ray's own step where numpy's stopped on
                # the largest step of all rays
                scale = np.maximum(1.0, np.abs(reference))
                assert np.max(np.abs(ours - reference) / scale) < 1e-7, (model.parameters(), parallax)


def test_the_compiled_rays_and_projection_equal_the_numpy_formulas() -> None:
    rng = np.random.default_rng(6)
    base = rig_parameters(load_rig("bumblebee_ptu_d46"))
    for _ in range(8):
        model = _odd_geometry(rng, base)
        g = model._packed(model.params_)
        pixels = rng.uniform(-400.0, 400.0, (500, 2))
        for cam in range(2):
            camera = reference_camera(model, cam)
            rays = np.empty((pixels.shape[0], 2))
            kernel.rays_into(g, cam, pixels, rays)
            np.testing.assert_allclose(rays, camera.rays(pixels)[:, :2], rtol=1e-10, atol=1e-12)
            v = np.column_stack([rng.normal(0.0, 0.8, (500, 2)), rng.uniform(-0.2, 1.5, 500)])
            projected = np.array([kernel.project(g, cam, *row) for row in v])
            np.testing.assert_allclose(projected, camera.project(v), rtol=1e-10, atol=1e-9)
