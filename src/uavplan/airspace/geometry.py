"""Vectorised geometry kernels shared by the cost and the potential field: segment frames,
center-to-segment offsets and distances over whole batches of segments (rows (dim, M))."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..workspace import Workspace, work_array

#: Elements of one temporary block (rows × segments × threats); small enough to stay in cache.
CHUNK_ELEMENTS = 2 ** 16


def row_blocks(rows: int, elements_per_row: int) -> list[slice]:
    """Row slices that keep one block below CHUNK_ELEMENTS elements."""
    step = max(1, CHUNK_ELEMENTS // max(1, elements_per_row))
    return [slice(i, min(rows, i + step)) for i in range(0, rows, step)]


def segment_frames(starts: np.ndarray, steps: np.ndarray, length: np.ndarray | None = None,
                   work: Workspace | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Each segment's frame as rows (w, M) → rows (û, a × û, a · û) and its length |ab| (given
    or computed; the rows in ``work``'s array "frames" when given).

    û = ab/|ab| is the unit direction (x̂ for a zero-length segment, which is then a point);
    a × û is a scalar in 2D and a vector in 3D. With these rows the projection u = (c − a)·û
    and the perpendicular (c − a) × û of every center c are one matrix product.
    """
    w = len(starts)
    if length is None:
        length = np.sqrt(np.einsum("jm,jm->m", steps, steps))
    rows = work_array(work, "frames", (4 if w == 2 else 7, starts.shape[1]))
    unit = rows[:w]
    np.divide(steps, np.where(length > 0.0, length, 1.0), out=unit)
    unit[0][length == 0.0] = 1.0
    if w == 2:
        np.multiply(starts[0], unit[1], out=rows[2])
        rows[2] -= starts[1] * unit[0]
    else:
        rows[3:6] = cross_rows(starts, unit)
    np.einsum("jm,jm->m", starts, unit, out=rows[-1])
    return rows, length


def cross_rows(a: np.ndarray | tuple, b: np.ndarray | tuple) -> list[np.ndarray]:
    """The cross product a × b of 3-vectors given as rows (3, M): its three component rows."""
    return [a[(j + 1) % 3] * b[(j + 2) % 3] - a[(j + 2) % 3] * b[(j + 1) % 3] for j in range(3)]


def frame_weights(centers: np.ndarray) -> np.ndarray:
    """Rows that map segment_frames' rows to (u; perpendicular components) for every center:
    shape (2K, 4) in 2D (u, then (c − a) × û), (4K, 7) in 3D (u, then the cross product's x, y, z)."""
    K, w = centers.shape
    W = np.zeros(((2 if w == 2 else 4) * K, 4 if w == 2 else 7))
    W[:K, :w], W[:K, -1] = centers, -1.0  # u = c·û − a·û
    if w == 2:  # c × û − a × û = c_x û_y − c_y û_x − a × û
        W[K:, 0], W[K:, 1], W[K:, 2] = -centers[:, 1], centers[:, 0], -1.0
        return W
    for j in range(3):  # (c × û)_j − (a × û)_j = c_k û_m − c_m û_k − (a × û)_j
        k, m = (j + 1) % 3, (j + 2) % 3
        block = W[(j + 1) * K:(j + 2) * K]
        block[:, m], block[:, k], block[:, 3 + j] = centers[:, k], -centers[:, m], -1.0
    return W


def segment_offsets(starts: np.ndarray, steps: np.ndarray, centers: np.ndarray,
                    weights: np.ndarray | None = None, length: np.ndarray | None = None,
                    work: Workspace | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Where each of K centers (K, w) lies from the closest point of each of M segments a + t·ab,
    t ∈ [0, 1] (starts a and steps ab as rows (w, M)), in the segment's frame; ``weights`` =
    frame_weights(centers); ``length`` = the segments' lengths, when known. Returns (offsets,
    frames), frames from segment_frames (both ``work``'s arrays when given).

    offsets has K rows of u − τ (the center's projection u = (c − a)·û on the segment's line,
    less the closest point's τ = clip(u, 0, |ab|)), then one (2D) or three (3D) blocks of K rows
    of the perpendicular (c − a) × û. The distance is the norm over the blocks. One matrix product
    gives u and the perpendicular for every pair, and no squares of coordinates are differenced,
    so the error is a few ulps of the coordinates (exact to rounding, like the direct formula).
    """
    K = len(centers)
    frames, length = segment_frames(starts, steps, length, work)
    weights = frame_weights(centers) if weights is None else weights
    offsets = np.matmul(weights, frames,
                        out=work_array(work, "offsets", (len(weights), frames.shape[1])))
    u = offsets[:K]
    tau = np.maximum(u, 0.0, out=work_array(work, "tau", u.shape))
    np.minimum(tau, length, out=tau)
    u -= tau
    return offsets, frames


def offset_norm2(offsets: np.ndarray, K: int, out: np.ndarray | None = None) -> np.ndarray:
    """Σ over the blocks of K rows of segment_offsets' offsets, squared: (K, M); in place when
    ``out`` is ``offsets`` (the offsets are then squared)."""
    squares = np.multiply(offsets, offsets, out=out)
    total = squares[:K]
    for j in range(1, len(offsets) // K):
        total += squares[j * K:(j + 1) * K]
    return total


def segment_distance(starts: np.ndarray, steps: np.ndarray, centers: np.ndarray,
                     weights: np.ndarray | None = None, length: np.ndarray | None = None,
                     work: Workspace | None = None) -> np.ndarray:
    """Distance from each of K centers (K, w) to each of M segments, (K, M): the norm of
    segment_offsets' offsets (same arguments; ``work``'s array "distance" when given)."""
    offsets = segment_offsets(starts, steps, centers, weights, length, work)[0]
    total = offset_norm2(offsets, len(centers), out=offsets)
    return np.sqrt(total, out=work_array(work, "distance", total.shape))


@dataclass(frozen=True, eq=False)
class RoundZones:
    """Round no-fly zones of one kind measured in ``width`` dimensions: disks or vertical
    cylinders (width 2, horizontal distance) or spheres (width 3); centres already centred.
    ``first`` is the index of the group's first zone among all of a cost model's zones."""

    centers: np.ndarray  # (K, width)
    radii: np.ndarray  # (K,)
    first: int
    weights: np.ndarray = field(init=False, repr=False)  # frame_weights(centers)

    def __post_init__(self) -> None:
        """Precompute the matrix that maps segment frames to offsets."""
        object.__setattr__(self, "weights", frame_weights(self.centers))

    @property
    def width(self) -> int:
        """How many coordinates the zones measure (2: disks / cylinders, 3: spheres)."""
        return int(self.centers.shape[1])

    def __len__(self) -> int:
        """The number of zones in the group."""
        return len(self.radii)

    def offsets(self, starts: np.ndarray, steps: np.ndarray) -> ZoneOffsets:
        """segment_offsets of every zone for segments given as centred rows (dim, M)."""
        w = self.width
        offsets, frames = segment_offsets(starts[:w], steps[:w], self.centers, self.weights)
        return ZoneOffsets(self, offsets, frames)


@dataclass(frozen=True, eq=False)
class ZoneOffsets:
    """Where a group's zones lie from the closest point of each segment (segment_offsets)."""

    zones: RoundZones
    offsets: np.ndarray  # (blocks · K, M)
    frames: np.ndarray  # segment_frames rows

    def norm2(self) -> np.ndarray:
        """Squared zone-to-segment distances (K, M)."""
        return offset_norm2(self.offsets, len(self.zones))

    def away(self, k: np.ndarray, m: np.ndarray) -> list[np.ndarray]:
        """World-axis rows (width, n) of the vector from centre k to the closest point of
        segment m, for paired index arrays k (zone within the group) and m (segment)."""
        K, off, frames = len(self.zones), self.offsets, self.frames
        along = off[k, m]  # u − τ: the closest point is along·û short of the center's foot
        if self.zones.width == 2:  # horizontal: the perpendicular (c − a) × û is a scalar
            ux, uy, cross = frames[0, m], frames[1, m], off[K + k, m]
            return [-along * ux - cross * uy, -along * uy + cross * ux]
        unit = frames[:3, m]  # sphere: away = −along·û − û × w with w = (c − a) × û
        perpendicular = cross_rows(unit, (off[K + k, m], off[2 * K + k, m], off[3 * K + k, m]))
        return list(-along * unit - perpendicular)
