"""The compiled (numba) part of the cost model's turn check (CostModel.turn) for the usual case,
every segment with a heading: corners, legs, their lengths and each corner's room, in one pass.

The values are NumPy's bit for bit (the same operations in the same order, sums in the order
np.bincount adds them; tests/test_cost.py): the heading changes come in from NumPy's arctan2,
and the corners' tangents go back to NumPy's tan. Imported only where numba is loaded already.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def corner_rooms(turned: np.ndarray, horizontal: np.ndarray, seg_len: np.ndarray,
                 scale: np.ndarray, collinear_angle: float, heading_rounding: float,
                 min_heading_length: float, paths: np.ndarray, angles: np.ndarray,
                 rooms: np.ndarray, leg_len: np.ndarray) -> int:
    """For paths whose segments (N, S) all have a heading: the corners (vertex j ≥ 1 where
    the heading change turned[n, j − 1] exceeds collinear_tolerance), in row order, as their
    path, heading change and room (half the shorter of the legs either side); their count.
    leg_len (N, S + 1) is work space (each path's leg lengths)."""
    N, S = seg_len.shape
    count = 0
    for n in range(N):
        for g in range(S + 1):
            leg_len[n, g] = 0.0
        leg = 0
        leg_len[n, 0] += seg_len[n, 0]
        first = count
        for j in range(1, S):
            u_len, v_len = horizontal[n, j - 1], horizontal[n, j]
            short = min(u_len, v_len)
            short = short if short >= min_heading_length or short != short else min_heading_length
            tolerance = collinear_angle + 2 * heading_rounding * scale[n] / short
            if turned[n, j - 1] > tolerance:
                leg += 1
                paths[count], angles[count], rooms[count] = n, turned[n, j - 1], leg
                count += 1
            leg_len[n, leg] += seg_len[n, j]
        for c in range(first, count):
            key = int(rooms[c])
            before, after = leg_len[n, key - 1], leg_len[n, key]
            rooms[c] = (before if (before <= after or before != before) else after) / 2
    return count
