"""Grey images in which a shirt's print is invisible and only the shading remains (Sec. VI-A).

The fold detector (:func:`~clothfold.perception.detect_fold_lines`) looks for thin dark shadow
lines. A shirt printed in more than one light colour (the default texture: white marker borders
on a light blue background, thin blue lines between the markers) shows its print as such lines in
an ordinary grey image. Shading scales a pixel's colour, so with RGB weights ``w`` solving
``w · c_k = 255`` for every print colour ``c_k`` the grey value ``rgb @ w`` is the shading alone
on every print colour, and black stays black. An extension: the paper's shirt needed no such step.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from clothfold._validation import as_array, as_image, as_vector, check_positive
from clothfold.errors import InvalidInputError

__all__ = ["print_colours", "print_grey_weights", "weighted_grey"]

_LUMA = np.array([0.299, 0.587, 0.114])
_MAX_WEIGHT = 1e35  # 3 * 255 * 1e35 stays below the float32 maximum


def print_grey_weights(colours: ArrayLike) -> NDArray[np.float64]:
    """RGB weights of a grey image in which the given print colours are equally bright.

    The weights solve ``w · c_k = 255`` for every colour ``c_k`` in the least-squares,
    minimum-norm sense (see the module notes).

    Parameters
    ----------
    colours : (N, 3) array_like of float
        The light print colours, RGB in [0, 255] (black ink excluded), N >= 1.

    Returns
    -------
    (3,) ndarray of float64
        Weights for ``rgb @ w`` (RGB in [0, 255], result in grey levels).
    """
    C = as_array(colours, "colours", (None, 3), min_len=1)
    if (C < 0).any() or (C > 255).any():
        raise InvalidInputError(f"colours: expected RGB values in [0, 255], got {C.tolist()}")
    if (C.max(axis=1) < 1.0).any():
        raise InvalidInputError("colours: expected light print colours, got black")
    return np.linalg.pinv(C / 255.0) @ np.ones(len(C))


def print_colours(texture: ArrayLike, *, min_fraction: float = 0.01) -> NDArray[np.float64]:
    """The light colours of a printed texture: those covering ``min_fraction`` of it.

    Parameters
    ----------
    texture : (H, W, 3) array_like of uint8
        The shirt texture (``TshirtMesh.texture``).
    min_fraction : float
        Least share of the texels a colour must cover, in (0, 1).

    Returns
    -------
    (N, 3) ndarray of float64
        The colours (RGB [0, 255]) brighter than a quarter of white, most frequent first.
    """
    img = as_image(texture, "texture", channels=(3,))
    frac = check_positive(min_fraction, "min_fraction")
    if frac >= 1.0:
        raise InvalidInputError(f"min_fraction: expected a value in (0, 1), got {min_fraction!r}")
    flat = img.reshape(-1, 3).astype(np.int32)
    keys, counts = np.unique(
        (flat[:, 0] << 16) | (flat[:, 1] << 8) | flat[:, 2], return_counts=True
    )
    colours = np.stack([keys >> 16, (keys >> 8) & 255, keys & 255], axis=1)
    keep = (counts >= frac * counts.sum()) & (colours.astype(float) @ _LUMA >= 64.0)
    order = np.argsort(-counts[keep], kind="stable")
    return colours[keep][order].astype(np.float64)


def weighted_grey(rgb: ArrayLike, weights: ArrayLike) -> NDArray[np.uint8]:
    """(H, W) grey image ``rgb @ weights`` clipped to [0, 255] (computed in float32).

    Parameters
    ----------
    rgb : (H, W, 3) array_like of uint8
        RGB image.
    weights : (3,) array_like of float
        RGB weights (:func:`print_grey_weights`).
    """
    img = as_image(rgb, "rgb", channels=(3,))
    w = as_vector(weights, "weights")
    if np.any(np.abs(w) > _MAX_WEIGHT):  # rgb @ w would overflow float32
        raise InvalidInputError(
            f"weights: expected values in [-{_MAX_WEIGHT:g}, {_MAX_WEIGHT:g}], got {w.tolist()}"
        )
    g = np.asarray(img, np.float32) @ np.asarray(w, np.float32)
    return np.clip(g, 0.0, 255.0).astype(np.uint8)
