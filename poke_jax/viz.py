"""Pictures of the world: image grids with pokes drawn as arrows, and PNG writing.

Host-side numpy/OpenCV helpers shared by the entry points and notebooks.
"""

from __future__ import annotations

import pathlib
from typing import Sequence

import cv2
import numpy as np

ARROW_RGB = (255, 40, 40)


def upscale(image: np.ndarray, scale: int) -> np.ndarray:
  """Nearest-neighbour enlargement of an [H, W, 3] image, keeping pixels crisp."""
  return np.repeat(np.repeat(image, scale, 0), scale, 1) if scale > 1 else image


def draw_arrow(image: np.ndarray, start_rc: np.ndarray, end_rc: np.ndarray, scale: int = 1,
               rgb: Sequence[int] = ARROW_RGB) -> np.ndarray:
  """Draws an arrow between pixel coordinates (row, col) of the unscaled image."""
  out = np.ascontiguousarray(image).copy()
  to_xy = lambda rc: (int(round((rc[1] + 0.5) * scale)), int(round((rc[0] + 0.5) * scale)))
  thickness = max(1, image.shape[0] // 128)
  cv2.arrowedLine(out, to_xy(start_rc), to_xy(end_rc), tuple(int(c) for c in rgb), thickness,
                  cv2.LINE_AA, tipLength=0.25)
  return out


def grid(images: Sequence[np.ndarray], columns: int, pad: int = 2,
         fill: int = 255) -> np.ndarray:
  """Tiles equally sized [H, W, 3] images into rows of `columns`."""
  h, w = images[0].shape[:2]
  rows = -(-len(images) // columns)
  out = np.full((rows * (h + pad) + pad, columns * (w + pad) + pad, 3), fill, np.uint8)
  for i, im in enumerate(images):
    r, c = divmod(i, columns)
    out[pad + r * (h + pad):pad + r * (h + pad) + h, pad + c * (w + pad):pad + c * (w + pad) + w] = im
  return out


def write_png(path: str | pathlib.Path, rgb: np.ndarray) -> pathlib.Path:
  """Writes an RGB uint8 image; raises OSError if it cannot be written."""
  path = pathlib.Path(path)
  if not cv2.imwrite(str(path), cv2.cvtColor(np.asarray(rgb, np.uint8), cv2.COLOR_RGB2BGR)):
    raise OSError(f'could not write {path}')
  return path


def caption(image: np.ndarray, lines: Sequence[str], rgb: Sequence[int] = (255, 255, 255)) -> np.ndarray:
  """Writes small text lines at the top-left of an image (with a dark outline)."""
  out = np.ascontiguousarray(image).copy()
  scale = max(0.3, image.shape[0] / 600)
  for i, text in enumerate(lines):
    org = (3, int(12 * scale / 0.4) * (i + 1))
    cv2.putText(out, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale, (0, 0, 0), 3, cv2.LINE_AA)
    cv2.putText(out, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale, tuple(rgb), 1, cv2.LINE_AA)
  return out


def histogram(values: np.ndarray, bins: int | np.ndarray, title: str, height: int = 200,
              width: int = 320) -> np.ndarray:
  """A bar chart of `np.histogram(values, bins)` as an RGB image, with title and range."""
  counts, edges = np.histogram(values, bins)
  out = np.full((height, width, 3), 255, np.uint8)
  top, bottom, left, right = 30, height - 25, 10, width - 10
  peak = max(counts.max(), 1)
  bar = (right - left) / len(counts)
  for i, c in enumerate(counts):
    x0, x1 = int(left + i * bar), int(left + (i + 1) * bar) - 1
    y0 = int(bottom - (bottom - top) * c / peak)
    cv2.rectangle(out, (x0, y0), (max(x0, x1), bottom), (60, 110, 200), -1)
  cv2.putText(out, title, (left, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
  for x, text in ((left, f'{edges[0]:.3g}'), (right - 40, f'{edges[-1]:.3g}')):
    cv2.putText(out, text, (x, height - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1,
                cv2.LINE_AA)
  cv2.putText(out, f'max {peak}', (right - 70, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (80, 80, 80),
              1, cv2.LINE_AA)
  return out


def line_chart(series: dict[str, tuple[Sequence[float], Sequence[float]]], title: str,
               height: int = 320, width: int = 640,
               palette: Sequence[Sequence[int]] = ((60, 110, 200), (230, 130, 40),
                                                   (70, 170, 90), (200, 60, 60),
                                                   (140, 100, 190), (120, 120, 120))
               ) -> np.ndarray:
  """Lines of {name: (x, y)} on shared axes as an RGB image, with a legend and the axes'
  ranges (learning curves: step against a metric)."""
  xs = np.concatenate([np.asarray(x, float) for x, _ in series.values()])
  ys = np.concatenate([np.asarray(y, float) for _, y in series.values()])
  x0, x1 = float(np.nanmin(xs)), float(np.nanmax(xs))
  y0, y1 = float(np.nanmin(ys)), float(np.nanmax(ys))
  x1, y1 = (x1 if x1 > x0 else x0 + 1), (y1 if y1 > y0 else y0 + 1)
  out = np.full((height, width, 3), 255, np.uint8)
  top, bottom, left, right = 36, height - 30, 60, width - 12
  px = lambda x: int(left + (right - left) * (x - x0) / (x1 - x0))
  py = lambda y: int(bottom - (bottom - top) * (y - y0) / (y1 - y0))
  cv2.rectangle(out, (left, top), (right, bottom), (200, 200, 200), 1)
  font = cv2.FONT_HERSHEY_SIMPLEX
  cv2.putText(out, title, (left, 22), font, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
  for text, org in ((f'{y1:.3g}', (4, top + 4)), (f'{y0:.3g}', (4, bottom)),
                    (f'{x0:.6g}', (left, height - 10)), (f'{x1:.6g}', (right - 50, height - 10))):
    cv2.putText(out, text, org, font, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
  for i, (name, (x, y)) in enumerate(series.items()):
    rgb = tuple(int(c) for c in palette[i % len(palette)])
    points = np.array([(px(a), py(b)) for a, b in zip(x, y) if np.isfinite(b)], np.int32)
    if len(points):
      cv2.polylines(out, [points], False, rgb, 2, cv2.LINE_AA)
    cv2.putText(out, name, (left + 8, top + 16 + 16 * i), font, 0.42, rgb, 1, cv2.LINE_AA)
  return out
