"""Colour images of radio fields, with OpenCV only (no plotting library in the core).

Images follow the image convention: row 0 is the NORTH edge of the hall (largest y), so
``image[i, j]`` shows grid cell ``(ny - 1 - i, j)``. Colours are RGB uint8.
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["RSRP_RANGE_DBM", "colorize", "radio_floor_image", "hatch"]

#: RSRP range mapped onto the colour scale [dBm]: poor (< -110) to excellent (>= -70).
RSRP_RANGE_DBM = (-115.0, -65.0)


def colorize(values: np.ndarray, vmin: float, vmax: float,
             colormap: int = cv2.COLORMAP_TURBO) -> np.ndarray:
    """Map a 2-D float array onto an RGB image, row order unchanged. Returns (H, W, 3) uint8."""
    scaled = np.clip((np.asarray(values, float) - vmin) / (vmax - vmin), 0.0, 1.0)
    bgr = cv2.applyColorMap((scaled * 255).astype(np.uint8), colormap)
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def hatch(image: np.ndarray, mask: np.ndarray, spacing: int = 6, thickness: int = 1,
          color: tuple[int, int, int] = (255, 255, 255), alpha: float = 0.7) -> np.ndarray:
    """Overlay diagonal hatching on the pixels where ``mask`` (same H, W) is True."""
    h, w = mask.shape
    yy, xx = np.mgrid[0:h, 0:w]
    stripes = ((xx + yy) % spacing) < thickness
    sel = mask & stripes
    out = image.copy()
    out[sel] = (alpha * np.array(color) + (1 - alpha) * out[sel]).astype(np.uint8)
    return out


def radio_floor_image(radio_map, pixels_per_cell: int = 1,
                      rsrp_range: tuple[float, float] = RSRP_RANGE_DBM) -> np.ndarray:
    """The serving-cell RSRP heatmap with handover regions hatched, row 0 = north.

    Args:
        radio_map: a `camp_mujoco.radio.RadioMap`.
        pixels_per_cell: upscaling factor (nearest neighbour), for sharper hatching.
        rsrp_range: dBm values mapped to the ends of the colour scale.

    Returns:
        (ny * pixels_per_cell, nx * pixels_per_cell, 3) uint8 RGB.
    """
    rsrp = np.flipud(radio_map.serving_rsrp_dbm)
    handover = np.flipud(radio_map.handover_region)
    if pixels_per_cell > 1:
        rsrp = np.kron(rsrp, np.ones((pixels_per_cell, pixels_per_cell)))
        handover = np.kron(handover, np.ones((pixels_per_cell, pixels_per_cell), bool))
    image = colorize(rsrp, *rsrp_range)
    spacing = max(4, 3 * pixels_per_cell)
    return hatch(image, handover, spacing=spacing, thickness=max(1, pixels_per_cell))
