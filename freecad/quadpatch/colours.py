"""The one patch colour scheme, shared by the 3D view and the PNG picture.

Why one module: the view and the picture used to compute their colours each
their own way, so the same patch looked different in each.  Why these
colours: FreeCAD's background is blue-grey, its selection green and its
preselection yellow, so patches take ten well-separated colours that are none
of those (no pale blues, no greens, no yellows), and leftover triangles a
neutral light grey.  Patches that touch get different colours when their
neighbours are known (:func:`colour_indices`, a greedy colouring of the patch
adjacency); without them consecutive patch indices differ.  Pure Python (no
FreeCAD, no numpy) so that both the GUI and the headless renderer can use it.
"""

#: Patch colours (r, g, b in 0..1): far from each other, from FreeCAD's
#: blue-grey background, its green selection and its yellow preselection.
PALETTE = (
    (0.91, 0.45, 0.13),   # orange
    (0.55, 0.24, 0.70),   # purple
    (0.84, 0.15, 0.22),   # red
    (0.06, 0.55, 0.62),   # teal
    (0.96, 0.68, 0.56),   # peach
    (0.45, 0.27, 0.12),   # brown
    (0.93, 0.42, 0.70),   # pink
    (0.16, 0.30, 0.78),   # strong blue
    (0.70, 0.52, 0.18),   # ochre
    (0.33, 0.12, 0.40),   # plum
)
#: Colour of a leftover triangle: neutral light grey, not a patch colour.
LEFTOVER = (0.80, 0.80, 0.78)
#: What the colours mean, for a legend or the status bar.
LEGEND = ("QuadPatch colours: each patch one colour, touching patches different colours; "
          "light grey: leftover triangles (planar faces)")


def patch_colour(index):
    """The colour of patch ``index`` when its neighbours are not known: consecutive indices differ."""
    return PALETTE[int(index) % len(PALETTE)]


def colour_indices(neighbours):
    """A palette index per patch such that patches that touch differ wherever the palette allows.

    ``neighbours``: per patch, the indices of the patches it touches.  Greedy
    in patch order (largest patches come first in a decomposition), each
    patch takes the colour its coloured neighbours use least, the least used
    one so far among those, then the lowest: deterministic.
    """
    chosen, used = [], [0] * len(PALETTE)
    for k, near in enumerate(neighbours):
        taken = [0] * len(PALETTE)
        for j in near:
            if j < k:
                taken[chosen[j]] += 1
        best = min(range(len(PALETTE)), key=lambda c: (taken[c], used[c], c))
        chosen.append(best)
        used[best] += 1
    return chosen


def patch_neighbours(patches):
    """Per patch, the sorted indices of the patches sharing a grid border vertex with it.

    ``patches``: objects with a ``grid`` (m+1, n+1) of vertex indices (core.model.Patch).
    """
    owners = {}
    for k, p in enumerate(patches):
        g = p.grid.tolist()
        border = set(g[0]) | set(g[-1]) | {row[0] for row in g} | {row[-1] for row in g}
        for v in border:
            owners.setdefault(v, set()).add(k)
    near = [set() for _ in patches]
    for ks in owners.values():
        for k in ks:
            near[k] |= ks
    return [sorted(n - {k}) for k, n in enumerate(near)]


def face_rgb(face_patch, colour_of_patch=None):
    """(r, g, b) per face whose patch indices are ``face_patch`` (-1 = leftover triangle).

    ``colour_of_patch``: palette index per patch (:func:`colour_indices`),
    or None for :func:`patch_colour`.
    """
    def rgb(k):
        if k < 0:
            return LEFTOVER
        if colour_of_patch is not None and k < len(colour_of_patch):
            return PALETTE[colour_of_patch[k] % len(PALETTE)]
        return patch_colour(k)
    return [rgb(int(k)) for k in face_patch]

