"""A bake as a NanoVDB file (`.nvdb`): one float level-set grid (docs/geometry.md, "NanoVDB"),
written from NanoVDB's published layout (ABI version 32.4), numpy only.

The mapping:
- index space is the lattice's sample index: voxel (i, j, k) is sample (i, j, k), at world
  position origin + h*(i, j, k) (the grid's map: scale h, translation origin);
- each kept brick is a leaf (8³ voxels at 8*coords), its values the bake's; a voxel is active
  where |value| < band*h (the narrow band; clamped values are inactive);
- every other 8³ of a lower node (16³ leaves) and 128³ of an upper node (32³ lower nodes) is an
  inactive tile of value side*band*h (-band*h inside, +band*h outside, +band*h past the
  lattice); a lower or upper node exists where a leaf, or a change of side, is inside it; the
  root holds the upper nodes (4096³ voxels each) that meet the lattice;
- the background is +band*h, the class LevelSet, the type Float; min/max and the active
  bounding boxes are filled, averages and deviations are not (their flags are off); the
  checksum is NanoVDB's partial one (CRC-32 of the grid, tree and root records).

Buffer layout: [grid 672 B][tree 64 B][root 64 B][root tiles 32 B each][upper nodes][lower
nodes][leaves], every record 32-byte aligned, nodes breadth-first; the file is the codec's
header (16 B), one grid's metadata (176 B and the name) and the buffer.
"""
from __future__ import annotations

import zlib
from pathlib import Path

import numpy as np

from .lattice import BRICK
from .sparse import SparseGrid

MAGIC = 0x304244566F6E614E  # "NanoVDB0", little-endian
VERSION = (32 << 21) | (4 << 10) | 2  # 32.4.2
GRID_BYTES, TREE_BYTES, ROOT_BYTES, TILE_BYTES = 672, 64, 64, 32
FLOAT, LEVEL_SET = 1, 1  # GridType, GridClass
HAS_BBOX, HAS_MINMAX, BREADTH_FIRST = 1 << 1, 1 << 2, 1 << 5
EMPTY32 = 0xFFFFFFFF
I32_MAX, I32_MIN = 2**31 - 1, -2**31

UPPER, LOWER = 5, 4  # log2 of an internal node's children a side


def internal_bytes(log2: int) -> tuple:
    """(size, offset of the table) of an internal node record with 2^log2 children a side."""
    masks = 2 * (1 << (3 * log2)) // 8
    table = -(-(24 + 8 + masks + 16) // 32) * 32
    return table + 8 * (1 << (3 * log2)), table


LEAF_BYTES = 96 + 4 * 512

LEAF = np.dtype([("bbox_min", "<i4", 3), ("bbox_dif", "u1", 3), ("flags", "u1"),
                 ("mask", "<u8", 8), ("min", "<f4"), ("max", "<f4"), ("avg", "<f4"),
                 ("dev", "<f4"), ("values", "<f4", 512)])
TILE = np.dtype([("key", "<u8"), ("child", "<i8"), ("state", "<u4"), ("value", "<f4"),
                 ("pad", "u1", 8)])
assert LEAF.itemsize == LEAF_BYTES and TILE.itemsize == TILE_BYTES


class Stats:
    """The active bounding box (index space, inclusive) and min/max of a node's subtree."""

    def __init__(self):
        self.lo = np.array([I32_MAX] * 3, dtype=np.int64)
        self.hi = np.array([I32_MIN] * 3, dtype=np.int64)
        self.vmin, self.vmax = np.inf, -np.inf

    def add(self, other: "Stats"):
        self.lo = np.minimum(self.lo, other.lo)
        self.hi = np.maximum(self.hi, other.hi)
        self.vmin, self.vmax = min(self.vmin, other.vmin), max(self.vmax, other.vmax)

    @property
    def empty(self) -> bool:
        return bool(np.any(self.lo > self.hi))

    def minmax(self) -> tuple:
        return (0.0, 0.0) if self.empty else (self.vmin, self.vmax)


def _bits(on: np.ndarray) -> bytes:
    """A NanoVDB mask: bit n in 64-bit word n >> 6, bit n & 63 (little-endian words)."""
    return np.packbits(on.astype(np.uint8).ravel(), bitorder="little").tobytes()


def _leaves(grid: SparseGrid, bg: np.float32):
    """The leaf records (M,) of LEAF and each leaf's Stats."""
    m = len(grid.coords)
    rec = np.zeros(m, dtype=LEAF)
    values = grid.values.reshape(m, 512)
    active = np.abs(values) < bg
    origin = grid.coords.astype(np.int64) * BRICK
    ijk = np.stack(np.meshgrid(*[np.arange(BRICK)] * 3, indexing="ij"), -1).reshape(1, 512, 3)
    on = active[:, :, None]
    any_on = active.any(axis=1)
    lo = np.where(on, ijk, BRICK).min(axis=1)
    hi = np.where(on, ijk, -1).max(axis=1)
    lo = np.where(any_on[:, None], lo, 0) + origin
    hi = np.where(any_on[:, None], hi, 0) + origin
    vmin = np.where(active, values, np.inf).min(axis=1, initial=np.inf)
    vmax = np.where(active, values, -np.inf).max(axis=1, initial=-np.inf)
    rec["bbox_min"] = lo
    rec["bbox_dif"] = hi - lo
    rec["flags"] = np.where(any_on, 2, 0)
    rec["mask"] = np.frombuffer(np.packbits(active, axis=1, bitorder="little").tobytes(),
                                dtype="<u8").reshape(m, 8)
    rec["min"] = np.where(any_on, vmin, 0)
    rec["max"] = np.where(any_on, vmax, 0)
    rec["values"] = values
    stats = []
    for r in range(m):
        st = Stats()
        if any_on[r]:
            st.lo, st.hi, st.vmin, st.vmax = lo[r], hi[r], float(vmin[r]), float(vmax[r])
        stats.append(st)
    return rec, stats


def _tile_sides(grid: SparseGrid, first: np.ndarray, span: int, count: int) -> np.ndarray:
    """For the count³ children (each `span` bricks a side) of a node whose first brick is
    `first`: the side of each (-1, +1; 0 where it holds a kept brick or both sides), int8
    (count, count, count). Bricks past the lattice are outside (+1)."""
    nb = np.array(grid.sides.shape)
    out = np.ones((count,) * 3, dtype=np.int8)
    hi = np.minimum(first + count * span, nb)
    if np.any(hi <= first):
        return out
    part = grid.sides[tuple(slice(f, h) for f, h in zip(first, hi))]
    whole = -(-(hi - first) // span)  # children that meet the lattice
    block = np.ones(tuple(whole * span), dtype=np.int8)
    block[tuple(slice(0, n) for n in part.shape)] = part
    b = block.reshape(whole[0], span, whole[1], span, whole[2], span)
    low, high = b.min(axis=(1, 3, 5)), b.max(axis=(1, 3, 5))
    out[tuple(slice(0, n) for n in whole)] = np.where((low == high) & (low != 0), low, 0)
    return out


def nanovdb_bytes(grid: SparseGrid, name: str = "sdf") -> bytes:
    """The whole `.nvdb` file of a 3D bake."""
    if grid.dim != 3:
        raise ValueError("NanoVDB grids are 3D")
    lat = grid.lattice
    bg = np.float32(grid.band * lat.h)
    leaves, leaf_stats = _leaves(grid, bg)
    coords = grid.coords.astype(np.int64)
    nb = np.array(lat.bricks)
    up_span, low_span = 1 << (UPPER + LOWER), 1 << LOWER  # in bricks: 512, 16

    # the upper nodes: every 4096³ that meets the lattice's bricks
    uppers = [np.array(u) for u in np.ndindex(*(-(-nb // up_span)))]
    # the lower nodes: every 128³ of a leaf, or of both sides
    lowers: dict = {}  # lower node (coords in 128³ units) -> list of leaf rows
    for r, c in enumerate(coords):
        lowers.setdefault(tuple(c // low_span), []).append(r)
    up_tiles = {}
    for u in uppers:
        sides = _tile_sides(grid, u * up_span, low_span, 1 << UPPER)
        up_tiles[tuple(u)] = sides
        for n in np.argwhere(sides == 0):
            lowers.setdefault(tuple(u * (1 << UPPER) + n), [])
    lower_keys = sorted(lowers, key=lambda k: (tuple(np.array(k) >> UPPER), k))
    # breadth-first order: leaves grouped by their lower node, in the lower nodes' order
    leaf_order = [r for k in lower_keys for r in sorted(lowers[k])]
    leaf_row = {r: i for i, r in enumerate(leaf_order)}

    upper_size = internal_bytes(UPPER)[0]
    lower_size = internal_bytes(LOWER)[0]
    root_at = GRID_BYTES + TREE_BYTES
    upper_at = root_at + ROOT_BYTES + TILE_BYTES * len(uppers)
    lower_at = upper_at + upper_size * len(uppers)
    leaf_at = lower_at + lower_size * len(lower_keys)
    total = leaf_at + LEAF_BYTES * len(leaf_order)
    buf = bytearray(total)

    def put(at: int, fmt: str, *values):
        a = np.array(values, dtype=fmt)
        buf[at:at + a.nbytes] = a.tobytes()

    def internal(at, log2, children, child_stats, tile_fill):
        """Write an internal node at byte `at`: `children` maps a child index to its byte
        offset in the buffer; the other entries are tiles of value sides*bg."""
        count = 1 << log2
        size, table = internal_bytes(log2)
        s = Stats()
        for cs in child_stats:
            s.add(cs)
        lo, hi = (s.lo, s.hi) if not s.empty else ([I32_MAX] * 3, [I32_MIN] * 3)
        put(at, "<i4", *lo, *hi)
        put(at + 24, "<u8", 2 if not s.empty else 1)
        child_on = np.zeros(count ** 3, dtype=bool)
        child_on[list(children)] = True
        masks = 2 * (count ** 3) // 8
        buf[at + 32 + masks // 2:at + 32 + masks] = _bits(child_on)  # the value mask stays 0
        put(at + 32 + masks, "<f4", *s.minmax(), 0.0, 0.0)
        tiles = np.zeros(count ** 3, dtype="<i8")
        values = (tile_fill.ravel().astype(np.float32) * bg).view("<u4").astype("<i8")
        tiles[:] = values  # a tile's float in the union's low 4 bytes
        for n, child in children.items():
            tiles[n] = child - at
        buf[at + table:at + size] = tiles.tobytes()
        return s

    # leaves
    ordered = leaves[np.array(leaf_order, dtype=np.int64)] if leaf_order else leaves
    buf[leaf_at:total] = ordered.tobytes()
    # lower nodes
    lower_stats, lower_byte = {}, {}
    for i, key in enumerate(lower_keys):
        at = lower_at + i * lower_size
        lower_byte[key] = at
        first = np.array(key) * low_span
        fill = _tile_sides(grid, first, 1, low_span)
        children, stats = {}, []
        for r in lowers[key]:
            local = coords[r] - first
            n = int((local[0] << (2 * LOWER)) | (local[1] << LOWER) | local[2])
            children[n] = leaf_at + LEAF_BYTES * leaf_row[r]
            stats.append(leaf_stats[r])
        lower_stats[key] = internal(at, LOWER, children, stats,
                                    np.where(fill == 0, 1, fill))
    # upper nodes
    root = Stats()
    tiles = np.zeros(len(uppers), dtype=TILE)
    for i, u in enumerate(uppers):
        at = upper_at + i * upper_size
        count = 1 << UPPER
        children, stats = {}, []
        for key in lower_keys:
            k = np.array(key)
            if np.all(k >> UPPER == u):
                local = k - u * count
                n = int((local[0] << (2 * UPPER)) | (local[1] << UPPER) | local[2])
                children[n] = lower_byte[key]
                stats.append(lower_stats[key])
        fill = up_tiles[tuple(u)]
        s = internal(at, UPPER, children, stats, np.where(fill == 0, 1, fill))
        root.add(s)
        x, y, z = (int(c) for c in u)  # the key: the origin's bits above 12, 21 bits an axis
        tiles[i] = (x << 42) | (y << 21) | z, at - root_at, 0, 0.0, 0
    buf[root_at + ROOT_BYTES:upper_at] = tiles.tobytes()
    lo, hi = (root.lo, root.hi) if not root.empty else ([I32_MAX] * 3, [I32_MIN] * 3)
    put(root_at, "<i4", *lo, *hi)
    put(root_at + 24, "<u4", len(uppers))
    put(root_at + 28, "<f4", bg, *root.minmax(), 0.0, 0.0)

    voxels = int(np.count_nonzero(np.abs(grid.values) < bg))
    # the tree
    tree = GRID_BYTES
    put(tree, "<u8", leaf_at - tree if leaf_order else 0, lower_at - tree if lower_keys else 0,
        upper_at - tree, root_at - tree)
    put(tree + 32, "<u4", len(leaf_order), len(lower_keys), len(uppers), 0, 0, 0)
    put(tree + 56, "<u8", voxels)
    # the grid
    h, origin = lat.h, np.array(lat.origin, dtype=np.float64)
    if root.empty:
        wlo = whi = np.zeros(3)
    else:
        wlo, whi = origin + h * root.lo, origin + h * (root.hi + 1)
    flags = HAS_MINMAX | BREADTH_FIRST | (0 if root.empty else HAS_BBOX)
    put(16, "<u4", VERSION, flags, 0, 1)  # version, flags, grid index, grid count
    put(32, "<u8", total)
    raw = name.encode("utf-8")[:255].decode("utf-8", "ignore").encode("utf-8")
    buf[40:40 + len(raw)] = raw
    eye, inv = np.eye(3).ravel() * h, np.eye(3).ravel() / h
    put(296, "<f4", *eye, *inv, *origin, 1.0)
    put(296 + 88, "<f8", *eye, *inv, *origin, 1.0)
    put(560, "<f8", *wlo, *whi, h, h, h)
    put(632, "<u4", LEVEL_SET, FLOAT)
    # mBlindMetadataOffset, its count and mData0..2 stay 0
    crc = zlib.crc32(bytes(buf[16:upper_at]))
    put(0, "<u8", MAGIC, (EMPTY32 << 32) | crc)  # partial: the second CRC is empty

    name_bytes = raw + b"\0"
    header = np.array([MAGIC], "<u8").tobytes() + np.array([VERSION], "<u4").tobytes() \
        + np.array([1, 0], "<u2").tobytes()  # one grid, no codec
    ilo, ihi = (lo, hi)
    meta = (np.array([total, total, _name_hash(raw), voxels], "<u8").tobytes()
            + np.array([FLOAT, LEVEL_SET], "<u4").tobytes()
            + np.array([*wlo, *whi], "<f8").tobytes()
            + np.array([*ilo, *ihi], "<i4").tobytes()
            + np.array([h, h, h], "<f8").tobytes()
            + np.array([len(name_bytes), len(leaf_order), len(lower_keys), len(uppers), 1,
                        0, 0, 0], "<u4").tobytes()
            + np.array([0, 0], "<u2").tobytes() + np.array([VERSION], "<u4").tobytes())
    assert len(meta) == 176
    return header + meta + name_bytes + bytes(buf)


def _name_hash(raw: bytes) -> int:
    """The codec's hash of a grid's name (the key its metadata is found by)."""
    h = 0
    for c in raw:
        overflow = h >> 56
        h = (h * 67 + c + overflow) & 0xFFFFFFFFFFFFFFFF
    return h


def write_nanovdb(path, grid: SparseGrid, name: str = "sdf") -> None:
    """Write the bake as `.nvdb`, whole or not at all."""
    from ..atomic import write_atomic

    data = nanovdb_bytes(grid, name)
    write_atomic(Path(path), lambda tmp: Path(tmp).write_bytes(data))
