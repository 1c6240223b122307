"""Forward-model files: :func:`save_model` and :func:`load_model` behind ``ForwardModel.save`` / ``ForwardModel.load``.

One ``.npz`` archive (no pickles), written atomically: the format name and version, the
hyper-parameters and fitted choices as JSON text, the prototypes, scale, gain, novelty scale, shift
range and, with one, the head geometry's state array. The reader takes format versions 2 and 3
(version 2 has no geometry and no fitted choices) and refuses anything else with a
:class:`ModelFileError` naming the file and the problem.
"""

from __future__ import annotations

import json
import os
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING, Any, BinaryIO

import numpy as np
import numpy.typing as npt

from saccade_core.atomic import atomic_write
from saccade_model.head_geometry import HeadGeometry
from saccade_model.local_regression import LOCAL_MODELS, N_INPUTS, N_OUTPUTS, metric_matrix

if TYPE_CHECKING:
    from saccade_model.forward_model import ForwardModel

__all__ = ["FORMAT_VERSION", "ModelFileError", "load_model", "save_model"]

FloatArray = npt.NDArray[np.float64]
FORMAT_VERSION = 3  # 2: the neighbour metric (input_space, disparity_weight, gain); 3: head geometry, chosen local model
_READABLE_VERSIONS = (2, 3)
_FORMAT_NAME = "saccade_learner.ForwardModel"
_REQUIRED = ("format", "format_version", "params", "prototype_inputs", "prototype_outputs", "scale")


class ModelFileError(ValueError):
    """A forward-model file is unreadable, damaged, of another kind or of another format version."""


def save_model(model: ForwardModel, path: str | os.PathLike[str]) -> Path:
    """Write ``model`` (fitted) to one ``.npz`` file at ``path``, atomically; returns the path."""
    params = model.get_params()
    if not (params["random_state"] is None or isinstance(params["random_state"], int)):
        params["random_state"] = None  # a Generator has no portable form; it only seeded the K-means start
    arrays = {
        "format": np.array(_FORMAT_NAME),
        "format_version": np.array(FORMAT_VERSION),
        "params": np.array(json.dumps(params, sort_keys=True)),
        "fitted": np.array(json.dumps({"local_model": model.local_model_, "selection": model.selection_}, sort_keys=True)),
        "prototype_inputs": model.prototype_inputs_,
        "prototype_outputs": model.prototype_outputs_,
        "scale": model.scale_,
        "gain": np.array(model.gain_),
        "novelty_scale": np.array(model.novelty_scale_),
        "shift_range": model.shift_range_,
    }
    if model.geometry_ is not None:
        arrays["geometry"] = model.geometry_.state_arrays()

    def write(stream: BinaryIO) -> None:
        np.savez(stream, **arrays)  # type: ignore[arg-type]

    return atomic_write(path, write)


def load_model(cls: type[ForwardModel], path: str | os.PathLike[str]) -> ForwardModel:
    """Read a model written by :func:`save_model` (format 2 or 3) as a ``cls``; :class:`ModelFileError` naming the
    file and the problem for anything else: unreadable, damaged, foreign, or with arrays of the wrong shape or kind."""
    file = Path(path)
    try:
        archive = np.load(file, allow_pickle=False)
    except (OSError, EOFError, ValueError, zipfile.BadZipFile, zipfile.LargeZipFile) as err:
        raise ModelFileError(f"{file}: cannot read a forward-model file: {err}") from err
    if not isinstance(archive, np.lib.npyio.NpzFile):
        raise ModelFileError(f"{file}: not a forward-model file (a single array, not an .npz archive)")
    try:
        with archive:
            contents = _Contents({name: archive[name] for name in archive.files})
    except (OSError, EOFError, ValueError, zipfile.BadZipFile, zipfile.LargeZipFile) as err:
        raise ModelFileError(f"{file}: cannot read a forward-model file: {err}") from err
    try:
        return _from_contents(cls, contents)
    except ModelFileError as err:
        raise ModelFileError(f"{file}: {err}") from err


class _Contents:
    """The arrays of a model file, read with checks of their kind and shape."""

    def __init__(self, arrays: dict[str, np.ndarray]) -> None:
        self.arrays = arrays

    def __contains__(self, name: str) -> bool:
        return name in self.arrays

    def text(self, name: str) -> str:
        value = self.arrays[name]
        if value.shape != () or value.dtype.kind != "U":
            raise ModelFileError(f"'{name}' must be a text scalar, got {value.dtype} of shape {value.shape}")
        return str(value)

    def number(self, name: str, default: float) -> float:
        """A positive number (``default`` when the file has none)."""
        if name not in self.arrays:
            return default
        value = self.arrays[name]
        if value.shape != () or value.dtype.kind not in "fiu" or not np.isfinite(value) or not float(value) > 0:
            raise ModelFileError(f"'{name}' must be a positive number, got {value.dtype} of shape {value.shape}: {value!r}")
        return float(value)

    def floats(self, name: str, shape: tuple[int, ...]) -> FloatArray:
        value = self.arrays[name]
        if value.dtype.kind not in "fiu" or value.shape != shape:
            raise ModelFileError(f"'{name}' must be numbers of shape {shape}, got {value.dtype} of shape {value.shape}")
        array = value.astype(np.float64)
        if not np.all(np.isfinite(array)):
            raise ModelFileError(f"'{name}' contains NaN or inf")
        return array


def _version(contents: _Contents) -> int:
    for name in _REQUIRED:
        if name not in contents:
            raise ModelFileError(f"not a forward-model file (no '{name}' array)")
    if contents.text("format") != _FORMAT_NAME:
        raise ModelFileError(f"not a forward-model file (format {contents.arrays['format']!r})")
    version = contents.arrays["format_version"]
    if version.shape != () or version.dtype.kind not in "iu" or int(version) not in _READABLE_VERSIONS:
        shown = version.item() if version.shape == () else version.tolist()
        raise ModelFileError(f"forward-model format version {shown!r}, this reader supports {' and '.join(str(v) for v in _READABLE_VERSIONS)}")
    return int(version)


def _fitted_settings(contents: _Contents, local_model: str) -> tuple[str, dict[str, float]]:
    """The fitted local model and the selection scores (a version-2 file: the hyper-parameter, no scores)."""
    if "fitted" not in contents:
        return local_model, {}
    try:
        fitted: Any = json.loads(contents.text("fitted"))
        return str(fitted["local_model"]), {str(k): float(v) for k, v in dict(fitted.get("selection", {})).items()}
    except (ValueError, TypeError, KeyError, AttributeError) as err:
        raise ModelFileError(f"invalid fitted settings: {err}") from err


def _from_contents(cls: type[ForwardModel], contents: _Contents) -> ForwardModel:
    version = _version(contents)
    try:
        params = json.loads(contents.text("params"))
        if not isinstance(params, dict):
            raise TypeError(f"the hyper-parameters are a {type(params).__name__}, not a mapping")
        if version == 2:  # before the geometry: the paper's model with the chosen local model
            params["geometry"] = "none"
        model = cls(**params)
    except (ValueError, TypeError) as err:
        raise ModelFileError(f"invalid hyper-parameters: {err}") from err
    pin = contents.arrays["prototype_inputs"]
    k = pin.shape[0] if pin.ndim == 2 else -1
    if k < 1:
        raise ModelFileError(f"prototype_inputs must be (K, {N_INPUTS}) with K >= 1, got shape {pin.shape}")
    scale = contents.floats("scale", (N_INPUTS + N_OUTPUTS,))
    if not np.all(scale > 0):
        raise ModelFileError(f"the scale must be positive, got {scale.tolist()!r}")
    model.scale_ = scale
    model.gain_ = contents.number("gain", 1.0)
    model.metric_ = metric_matrix(model.input_space, model.gain_, float(model.disparity_weight))
    model.kmeans_ = None
    model.local_model_, model.selection_ = _fitted_settings(contents, str(model.local_model))
    if model.local_model_ not in LOCAL_MODELS:
        raise ModelFileError(f"the fitted local model must be one of {LOCAL_MODELS}, got {model.local_model_!r}")
    model.geometry_ = None
    if "geometry" in contents:
        try:
            model.geometry_ = HeadGeometry.from_state_array(contents.floats("geometry", contents.arrays["geometry"].shape))
        except ValueError as err:
            raise ModelFileError(f"invalid head geometry: {err}") from err
    model._set_prototypes(contents.floats("prototype_inputs", (k, N_INPUTS)), contents.floats("prototype_outputs", (k, N_OUTPUTS)))
    model.novelty_scale_ = contents.number("novelty_scale", 1.0)
    model.shift_range_ = contents.floats("shift_range", (2,)) if "shift_range" in contents else np.full(2, np.inf)
    model.selection_problems_ = ()
    return model
