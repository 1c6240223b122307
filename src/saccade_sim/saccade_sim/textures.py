"""Surface textures: scikit-image photographs and seeded procedural generators, 8-bit grey.

Every procedural texture is a pure function of its :class:`TextureSpec` and the surface size, so a
scene renders the same on every machine. Feature sizes are given in metres on the surface, so a
texture keeps its physical scale whatever its texel density. Generators (``kind``):

* ``photo``: a ``skimage.data`` photograph (only the ones shipped offline), stretched over the surface;
* ``noise``: fractal (multi-octave) smooth noise blobs between ``min_scale_m`` and ``max_scale_m``;
* ``clutter``: random rectangles, ellipses, discs and strokes ("posters, labels, objects") of
  log-uniform sizes on a noise background;
* ``collage``: random crops of the shipped photographs pasted at random sizes on a noise background;
* ``checker``: a checkerboard whose squares each get their own random grey level, plus noise;
* ``uniform``: one grey level;
* ``dot``: a calibration target, a Gaussian dot of ``sigma_m`` and grey ``level`` centred on a
  ``background`` (for checking the renderer against the ground truth to sub-pixel accuracy).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from .config_io import ConfigError, get_float, get_int, get_str, reject_unknown

__all__ = [
    "PHOTOS",
    "TEXTURE_KINDS",
    "TextureSpec",
    "make_texture",
    "photo",
    "texture_pyramid",
    "texture_size",
    "texture_spec_from_dict",
]

UInt8Image = npt.NDArray[np.uint8]

# The skimage.data images that ship with scikit-image (the others are downloaded on first use).
PHOTOS: tuple[str, ...] = (
    "astronaut",
    "brick",
    "camera",
    "cat",
    "chelsea",
    "clock",
    "coffee",
    "coins",
    "colorwheel",
    "grass",
    "gravel",
    "horse",
    "hubble_deep_field",
    "immunohistochemistry",
    "moon",
    "page",
    "rocket",
    "text",
    "retina",
    "cell",
    "shepp_logan_phantom",
)
# Photographs with rich, non-repetitive detail, used by the collage generator.
_COLLAGE_PHOTOS = (
    "astronaut",
    "camera",
    "cat",
    "coffee",
    "rocket",
    "hubble_deep_field",
    "immunohistochemistry",
    "chelsea",
    "coins",
    "clock",
    "moon",
    "retina",
    "cell",
    "page",
    "text",
    "gravel",
)

# kind -> {parameter: (default, minimum, maximum)}
TEXTURE_KINDS: dict[str, dict[str, tuple[float, float, float]]] = {
    "photo": {},
    "uniform": {"level": (128.0, 0.0, 255.0)},
    "dot": {"level": (0.0, 0.0, 255.0), "background": (200.0, 0.0, 255.0), "sigma_m": (0.01, 1e-5, 10.0)},
    "noise": {"min_scale_m": (0.01, 1e-4, 10.0), "max_scale_m": (0.3, 1e-4, 10.0), "std": (45.0, 0.0, 128.0)},
    "clutter": {"min_size_m": (0.015, 1e-4, 10.0), "max_size_m": (0.35, 1e-4, 10.0), "shapes_per_m2": (120.0, 0.0, 1e5)},
    "collage": {"min_size_m": (0.05, 1e-4, 10.0), "max_size_m": (0.5, 1e-4, 10.0), "patches_per_m2": (25.0, 0.0, 1e4)},
    "checker": {"square_m": (0.05, 1e-4, 10.0), "noise_std": (12.0, 0.0, 128.0)},
}
_MAX_TEXELS_PER_SIDE = 8192


@dataclass(frozen=True)
class TextureSpec:
    """How to make one surface's texture."""

    kind: str  # one of TEXTURE_KINDS
    seed: int = 0
    texels_per_m: float = 250.0  # procedural kinds; photos are stretched over the surface instead
    image: str = ""  # photo name (kind "photo")
    params: tuple[tuple[str, float], ...] = ()  # generator parameters (see TEXTURE_KINDS)
    contrast: float = 1.0  # grey levels scaled about 128: models surface reflectance and lighting
    brightness: float = 0.0  # grey-level offset

    def param(self, name: str) -> float:
        """A generator parameter, or its default."""
        return dict(self.params).get(name, TEXTURE_KINDS[self.kind][name][0])


def texture_spec_from_dict(data: Mapping[str, Any], prefix: str, default_seed: int, default_density: float) -> TextureSpec:
    """Validate a texture mapping from a scene file (``prefix`` names it in errors)."""
    kind = get_str(data, "type", prefix, choices=tuple(TEXTURE_KINDS))
    common = ("type", "seed", "texels_per_m", "contrast", "brightness")
    allowed = common + (("image",) if kind == "photo" else ()) + tuple(TEXTURE_KINDS[kind])
    reject_unknown(data, allowed, prefix)
    image = ""
    if kind == "photo":
        image = get_str(data, "image", prefix, choices=PHOTOS)
    params = tuple((name, get_float(data, name, prefix, default, minimum=low, maximum=high)) for name, (default, low, high) in TEXTURE_KINDS[kind].items())
    spec = TextureSpec(
        kind=kind,
        seed=get_int(data, "seed", prefix, default_seed, minimum=0),
        texels_per_m=get_float(data, "texels_per_m", prefix, default_density, minimum=1.0, maximum=1e5),
        image=image,
        params=params,
        contrast=get_float(data, "contrast", prefix, 1.0, minimum=0.0, maximum=10.0),
        brightness=get_float(data, "brightness", prefix, 0.0, minimum=-255.0, maximum=255.0),
    )
    for low_key, high_key in (("min_scale_m", "max_scale_m"), ("min_size_m", "max_size_m")):
        if low_key in TEXTURE_KINDS[kind] and spec.param(low_key) > spec.param(high_key):
            raise ConfigError(f"key '{prefix}.{low_key}' ({spec.param(low_key)}) exceeds '{prefix}.{high_key}' ({spec.param(high_key)})")
    return spec


@functools.lru_cache(maxsize=32)
def photo(name: str) -> UInt8Image:
    """A shipped ``skimage.data`` photograph as 8-bit grey (read-only array)."""
    if name not in PHOTOS:
        raise ValueError(f"unknown photo {name!r}; available offline: {list(PHOTOS)}")
    import skimage.data  # deferred: importing scikit-image is slow  # noqa: PLC0415

    image = np.asarray(getattr(skimage.data, name)())
    if image.dtype == np.bool_:
        image = image.astype(np.uint8) * 255
    elif image.dtype != np.uint8:
        image = np.clip(image.astype(np.float64) * (255.0 / max(float(image.max()), 1e-12)), 0.0, 255.0).astype(np.uint8)
    if image.ndim == 3:
        image = cv2.cvtColor(image[..., :3], cv2.COLOR_RGB2GRAY)
    image = np.ascontiguousarray(image)
    image.setflags(write=False)
    return image


def texture_size(spec: TextureSpec, size_m: tuple[float, float]) -> tuple[int, int]:
    """``(width, height)`` in texels of the texture for a surface of ``size_m`` (width, height) metres."""
    if spec.kind == "photo":
        height, width = photo(spec.image).shape
        return width, height
    width = max(2, math.ceil(size_m[0] * spec.texels_per_m))
    height = max(2, math.ceil(size_m[1] * spec.texels_per_m))
    if max(width, height) > _MAX_TEXELS_PER_SIDE:
        raise ValueError(
            f"texture of {width}x{height} texels for a {size_m[0]}x{size_m[1]} m surface at {spec.texels_per_m} texels/m "
            f"exceeds {_MAX_TEXELS_PER_SIDE} per side; lower texels_per_m or split the surface"
        )
    return width, height


def make_texture(spec: TextureSpec, size_m: tuple[float, float]) -> UInt8Image:
    """The ``(height, width)`` 8-bit texture for a surface of ``size_m`` = (width, height) metres."""
    width, height = texture_size(spec, size_m)
    rng = np.random.default_rng(spec.seed)
    scale = spec.texels_per_m
    if spec.kind == "photo":
        grey = photo(spec.image).astype(np.float32)
    elif spec.kind == "uniform":
        grey = np.full((height, width), spec.param("level"), np.float32)
    elif spec.kind == "dot":
        sigma = spec.param("sigma_m") * scale
        xs, ys = np.arange(width) - (width - 1) / 2.0, np.arange(height) - (height - 1) / 2.0
        profile = np.exp(-0.5 * (ys[:, None] ** 2 + xs[None, :] ** 2) / sigma**2).astype(np.float32)
        grey = spec.param("background") + (spec.param("level") - spec.param("background")) * profile
    elif spec.kind == "noise":
        grey = 128.0 + _fractal_noise(rng, (height, width), spec.param("min_scale_m") * scale, spec.param("max_scale_m") * scale, spec.param("std"))
    elif spec.kind == "clutter":
        grey = _clutter(rng, (height, width), spec.param("min_size_m") * scale, spec.param("max_size_m") * scale, spec.param("shapes_per_m2") / scale**2)
    elif spec.kind == "collage":
        grey = _collage(rng, (height, width), spec.param("min_size_m") * scale, spec.param("max_size_m") * scale, spec.param("patches_per_m2") / scale**2)
    elif spec.kind == "checker":
        grey = _checker(rng, (height, width), spec.param("square_m") * scale, spec.param("noise_std"))
    else:  # validated by texture_spec_from_dict; a programmatic spec may still be wrong
        raise ValueError(f"unknown texture kind {spec.kind!r}; known: {list(TEXTURE_KINDS)}")
    grey = (grey - 128.0) * spec.contrast + 128.0 + spec.brightness
    return np.clip(np.rint(grey), 0.0, 255.0).astype(np.uint8)


def texture_pyramid(image: UInt8Image, min_side: int = 8) -> tuple[UInt8Image, ...]:
    """Mip levels of ``image`` by :func:`cv2.pyrDown` (level ``L`` texel ``i`` is level-0 coordinate ``2**L * i``)."""
    levels = [np.ascontiguousarray(image)]
    while min(levels[-1].shape[:2]) >= 2 * min_side:
        levels.append(np.asarray(cv2.pyrDown(levels[-1]), dtype=np.uint8))
    return tuple(levels)


def _fractal_noise(rng: np.random.Generator, shape: tuple[int, int], min_scale: float, max_scale: float, std: float) -> npt.NDArray[np.float32]:
    """Zero-mean smooth noise with octaves from ``max_scale`` down to ``min_scale`` texels, standard deviation ``std``."""
    height, width = shape
    total = np.zeros(shape, np.float32)
    octave = max(max_scale, 1.0)
    while True:
        step = max(octave, 1.0)
        small = rng.standard_normal((math.ceil(height / step) + 3, math.ceil(width / step) + 3)).astype(np.float32)
        big = cv2.resize(small, (max(width, round(small.shape[1] * step)), max(height, round(small.shape[0] * step))), interpolation=cv2.INTER_CUBIC)
        offset = round(step)
        total += big[offset : offset + height, offset : offset + width] * np.float32(math.sqrt(step))
        if octave <= max(min_scale, 1.0):
            break
        octave /= 2.0
    spread = float(total.std())
    return total * np.float32(std / spread) if spread > 0.0 else total


def _clutter(rng: np.random.Generator, shape: tuple[int, int], min_size: float, max_size: float, per_texel2: float) -> npt.NDArray[np.float32]:
    """Random shapes of log-uniform size (texels) and random grey on a noise background."""
    height, width = shape
    canvas = np.clip(128.0 + _fractal_noise(rng, shape, max(min_size, 2.0), max_size * 2.0, 35.0), 0, 255).astype(np.uint8)
    count = rng.poisson(per_texel2 * width * height)
    sizes = np.sort(np.exp(rng.uniform(math.log(max(min_size, 1.5)), math.log(max(max_size, 2.0)), count)))[::-1]
    for size in sizes:  # large first, so small detail stays on top
        centre = (float(rng.uniform(-0.1, 1.1) * width), float(rng.uniform(-0.1, 1.1) * height))
        level = int(rng.integers(0, 256))
        aspect = float(np.exp(rng.uniform(-1.0, 1.0)))
        axes = (max(1.0, size * aspect / 2.0), max(1.0, size / aspect / 2.0))
        angle = float(rng.uniform(0.0, 180.0))
        kind = rng.integers(0, 5)
        if kind == 0:
            box = cv2.boxPoints((centre, (2 * axes[0], 2 * axes[1]), angle))
            cv2.fillConvexPoly(canvas, np.rint(box * 16).astype(np.int32), level, cv2.LINE_AA, 4)
        elif kind == 1:
            cv2.ellipse(canvas, (centre, (2 * axes[0], 2 * axes[1]), angle), level, -1, cv2.LINE_AA)
        elif kind == 2:
            cv2.ellipse(canvas, (centre, (2 * axes[0], 2 * axes[1]), angle), level, max(1, round(size / 12)), cv2.LINE_AA)
        elif kind == 3:
            points = np.array(centre) + rng.normal(0.0, size / 2.0, (int(rng.integers(2, 6)), 2))
            cv2.polylines(canvas, [np.rint(points * 16).astype(np.int32)], False, level, max(1, round(size / 15)), cv2.LINE_AA, 4)
        else:
            n = int(rng.integers(3, 7))
            angles = np.sort(rng.uniform(0.0, 2 * math.pi, n))
            radii = rng.uniform(0.3, 1.0, n) * size / 2.0
            points = np.array(centre) + np.stack([radii * np.cos(angles), radii * np.sin(angles)], axis=-1)
            cv2.fillPoly(canvas, [np.rint(points * 16).astype(np.int32)], level, cv2.LINE_AA, 4)
    grain = _fractal_noise(rng, shape, 1.0, max(min_size, 2.0), 6.0)
    return np.asarray(canvas.astype(np.float32) + grain, dtype=np.float32)


def _collage(rng: np.random.Generator, shape: tuple[int, int], min_size: float, max_size: float, per_texel2: float) -> npt.NDArray[np.float32]:
    """Random crops of the shipped photographs, pasted at log-uniform sizes (texels) on a noise background."""
    height, width = shape
    canvas = np.clip(128.0 + _fractal_noise(rng, shape, max(min_size / 4, 2.0), max_size, 40.0), 0, 255).astype(np.float32)
    count = max(1, rng.poisson(per_texel2 * width * height))
    for size in np.sort(np.exp(rng.uniform(math.log(max(min_size, 4.0)), math.log(max(max_size, 8.0)), count)))[::-1]:
        source = photo(_COLLAGE_PHOTOS[int(rng.integers(0, len(_COLLAGE_PHOTOS)))])
        aspect = float(np.exp(rng.uniform(-0.5, 0.5)))
        out_w, out_h = max(4, round(size * aspect)), max(4, round(size / aspect))
        crop = max(16, min(source.shape) // int(rng.integers(1, 4)))
        cy, cx = int(rng.integers(0, source.shape[0] - crop + 1)), int(rng.integers(0, source.shape[1] - crop + 1))
        patch = source[cy : cy + crop, cx : cx + crop]
        if rng.random() < 0.5:
            patch = patch[:, ::-1]
        interpolation = cv2.INTER_AREA if out_w < crop else cv2.INTER_CUBIC
        patch = np.asarray(cv2.resize(np.ascontiguousarray(patch), (out_w, out_h), interpolation=interpolation), dtype=np.uint8)
        x0, y0 = int(rng.integers(-out_w // 2, width - out_w // 2)), int(rng.integers(-out_h // 2, height - out_h // 2))
        xs, ys = slice(max(x0, 0), min(x0 + out_w, width)), slice(max(y0, 0), min(y0 + out_h, height))
        if xs.start < xs.stop and ys.start < ys.stop:
            canvas[ys, xs] = patch[ys.start - y0 : ys.stop - y0, xs.start - x0 : xs.stop - x0]
    return np.asarray(canvas, dtype=np.float32)


def _checker(rng: np.random.Generator, shape: tuple[int, int], square: float, noise_std: float) -> npt.NDArray[np.float32]:
    """Checkerboard of ``square`` texels, every square its own grey, plus fine noise (not repetitive)."""
    height, width = shape
    square = max(square, 2.0)
    rows, cols = math.ceil(height / square) + 1, math.ceil(width / square) + 1
    parity = (np.add.outer(np.arange(rows), np.arange(cols)) % 2).astype(np.float32)
    levels = np.where(parity > 0, rng.uniform(150, 245, (rows, cols)), rng.uniform(10, 110, (rows, cols))).astype(np.float32)
    yy = (np.arange(height) / square).astype(np.int64)
    xx = (np.arange(width) / square).astype(np.int64)
    board = levels[yy[:, None], xx[None, :]]
    board = np.asarray(cv2.GaussianBlur(board, (0, 0), 0.5), dtype=np.float32)
    return board + _fractal_noise(rng, shape, 1.0, max(square / 2, 2.0), noise_std)
