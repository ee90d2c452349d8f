"""The properties every decomposition must have, checked from first principles.

Nothing here trusts the core's own bookkeeping: cells are re-derived from the
input triangles, and positions (not indices) decide which vertices are equal,
since the core joins vertices at equal positions.
"""
import numpy as np


def _position_ids(vertices):
    """Same id for input vertices at exactly the same position."""
    _, ids = np.unique(np.asarray(vertices, dtype=np.float64), axis=0, return_inverse=True)
    return ids.reshape(-1)


def check_decomposition(vertices, triangles, dec):
    vertices = np.asarray(vertices, dtype=np.float64)
    triangles = np.asarray(triangles, dtype=np.int64)
    pid = _position_ids(vertices)
    tri_p = pid[triangles]
    m = len(triangles)
    seen = np.zeros(m, dtype=np.int64)
    for k, patch in enumerate(dec.patches):
        g = np.asarray(patch.grid)
        assert g.ndim == 2 and g.shape[0] >= 2 and g.shape[1] >= 2, f"patch {k}: grid shape {g.shape}"
        assert g.min() >= 0 and g.max() < len(vertices), f"patch {k}: vertex index out of range"
        rows, cols = g.shape[0] - 1, g.shape[1] - 1
        tris = np.asarray(patch.triangles)
        assert tris.shape == (2 * rows * cols,), f"patch {k}: {tris.shape} triangles for {rows}x{cols} cells"
        gp = pid[g]
        pr, pc = patch.periodic
        core = gp
        if pr:
            assert np.array_equal(gp[-1], gp[0]), f"patch {k}: periodic rows but last row != first"
            core = core[:-1]
        if pc:
            assert np.array_equal(gp[:, -1], gp[:, 0]), f"patch {k}: periodic columns but last col != first"
            core = core[:, :-1]
        assert len(np.unique(core)) == core.size, f"patch {k}: a vertex appears twice in the grid"
        if pr:
            assert rows >= 3, f"patch {k}: periodic with period {rows}"
        if pc:
            assert cols >= 3, f"patch {k}: periodic with period {cols}"
        for i in range(rows):
            for j in range(cols):
                t1, t2 = tris[2 * (i * cols + j)], tris[2 * (i * cols + j) + 1]
                corners = [gp[i, j], gp[i, j + 1], gp[i + 1, j + 1], gp[i + 1, j]]
                a, b = set(tri_p[t1].tolist()), set(tri_p[t2].tolist())
                assert len(a) == 3 and len(b) == 3, f"patch {k} cell {i},{j}: degenerate triangle"
                assert a | b == set(corners), f"patch {k} cell {i},{j}: triangles do not make the cell"
                diag = a & b
                assert len(diag) == 2, f"patch {k} cell {i},{j}: triangles share {len(diag)} vertices"
                assert diag in ({corners[0], corners[2]}, {corners[1], corners[3]}), \
                    f"patch {k} cell {i},{j}: shared edge is a side, not a diagonal"
        np.add.at(seen, tris, 1)
    assert seen.max(initial=0) <= 1, "a triangle is used by two patches (or twice in one)"
    covered = np.flatnonzero(seen)
    leftover = np.asarray(dec.leftover_triangles)
    assert len(np.intersect1d(covered, leftover)) == 0, "a triangle is both covered and left over"
    assert len(covered) + len(leftover) == m, "covered + leftover is not all triangles"
    assert np.array_equal(np.sort(np.concatenate([covered, leftover])), np.arange(m))
    s = dec.stats
    assert s["triangles"] == m
    assert s["patches"] == len(dec.patches)
    assert abs(s["coverage"] - len(covered) / m) < 1e-12
    assert s["covered_triangles"] == len(covered)
    assert s["leftover_triangles"] == len(leftover)
    assert s["patches_ge2_quads"] == sum(1 for p in dec.patches if p.quads >= 2)
    return len(covered) / m
