"""ROS image messages to the 8-bit grey arrays of a ``stereo`` stream, through OpenCV.

Colour becomes grey by OpenCV's ``cvtColor`` (ITU-R BT.601 weights, 0.299 R + 0.587 G + 0.114 B);
Bayer mosaics are demosaiced to grey with OpenCV's pattern-named codes (``COLOR_BayerRGGB2GRAY`` for
ROS's ``bayer_rggb8``: the names agree, unlike OpenCV's older ``BayerBG`` aliases of the same code).
Only 8-bit encodings are accepted: scaling 10-, 12- or 16-bit pixels to 8 bits is a choice (a
shift? a stretch?) that belongs to the user, so those are refused with a message saying so.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..errors import FileFormatError

__all__ = ["compressed_to_grey", "image_to_grey"]

# encoding -> (channels, cvtColor code or None for grey already)
_ENCODINGS: dict[str, tuple[int, int | None]] = {
    "mono8": (1, None),
    "8uc1": (1, None),
    "rgb8": (3, cv2.COLOR_RGB2GRAY),
    "bgr8": (3, cv2.COLOR_BGR2GRAY),
    "8uc3": (3, cv2.COLOR_BGR2GRAY),  # OpenCV's own layout, as cv_bridge reads it
    "rgba8": (4, cv2.COLOR_RGBA2GRAY),
    "bgra8": (4, cv2.COLOR_BGRA2GRAY),
    "8uc4": (4, cv2.COLOR_BGRA2GRAY),
    "bayer_rggb8": (1, cv2.COLOR_BayerRGGB2GRAY),
    "bayer_bggr8": (1, cv2.COLOR_BayerBGGR2GRAY),
    "bayer_gbrg8": (1, cv2.COLOR_BayerGBRG2GRAY),
    "bayer_grbg8": (1, cv2.COLOR_BayerGRBG2GRAY),
}


def image_to_grey(msg: object, where: str) -> np.ndarray:
    """A ``sensor_msgs/Image`` as ``(H, W)`` uint8. ``where`` names the message in errors.

    Raises:
        FileFormatError: an encoding that is not 8-bit (see the module docstring), or a data buffer
            shorter than ``height * step``.
    """
    enc = str(msg.encoding).lower()
    if enc not in _ENCODINGS:
        raise FileFormatError(
            f"{where}: image encoding {msg.encoding!r} is not supported; expected one of {sorted(_ENCODINGS)} "
            "(convert 16-bit or float images to 8 bits before reading: the scaling is yours to choose)"
        )
    channels, code = _ENCODINGS[enc]
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    data = np.asarray(msg.data, dtype=np.uint8)
    if h <= 0 or w <= 0 or step < w * channels or data.size < h * step:
        raise FileFormatError(
            f"{where}: image {h}x{w} {msg.encoding} with step {step} needs {h * step} bytes and step >= "
            f"{w * channels}; the message has {data.size} bytes"
        )
    # Rows may be padded (step > width * channels): view the rows, then drop the padding.
    rows = data[: h * step].reshape(h, step)[:, : w * channels]
    img = rows.reshape(h, w) if channels == 1 else rows.reshape(h, w, channels)
    if code is not None:
        img = cv2.cvtColor(np.ascontiguousarray(img), code)
    return np.ascontiguousarray(img, dtype=np.uint8)


def compressed_to_grey(msg: object, where: str) -> np.ndarray:
    """A ``sensor_msgs/CompressedImage`` (JPEG, PNG, ...: whatever OpenCV decodes) as ``(H, W)`` uint8.

    The image is decoded as stored (OpenCV's BGR or BGRA order for colour) and made grey as
    :func:`image_to_grey` does, so that a PNG of an image gives exactly the grey of the raw image.

    Raises:
        FileFormatError: data OpenCV cannot decode, or a decoded image that is not 8-bit.
    """
    data = np.asarray(msg.data, dtype=np.uint8)
    img = cv2.imdecode(data, cv2.IMREAD_UNCHANGED) if data.size else None
    if img is None:
        raise FileFormatError(
            f"{where}: compressed image (format {msg.format!r}, {data.size} bytes) could not be decoded by OpenCV"
        )
    if img.dtype != np.uint8:
        raise FileFormatError(
            f"{where}: compressed image (format {msg.format!r}) decodes to {img.dtype} pixels; expected 8-bit "
            "(the scaling of deeper images is yours to choose)"
        )
    if img.ndim == 3:
        code = {3: cv2.COLOR_BGR2GRAY, 4: cv2.COLOR_BGRA2GRAY}.get(img.shape[2])
        img = img[:, :, 0] if code is None else cv2.cvtColor(img, code)
    return np.ascontiguousarray(img, dtype=np.uint8)
