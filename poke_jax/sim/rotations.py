"""Headings of object poses, for the simulation (JAX arrays, under jit) and the host-side
metrics (numpy arrays) alike: this module imports neither JAX nor MuJoCo, so that tools
reading results files (`experiments/compare_planners.py`) start in a second."""

from __future__ import annotations

import numpy as np


def yaw_from_quat(quat):
  """Heading (rotation about world z) of [..., 4] wxyz quaternions, in the array type it
  is given: numpy for numpy, JAX for JAX arrays and tracers."""
  arctan2 = (quat.__array_namespace__().arctan2 if hasattr(quat, '__array_namespace__')
             else np.arctan2)
  w, x, y, z = (quat[..., i] for i in range(4))
  return arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
