"""Rectangle dissection of rectilinear polygons (freecad.quadpatch.core.paper.rectangles).

The greedy is checked against a literal transcription of the paper's
procedure; its two front ends (plain Python for small masks, numpy for large
ones) are checked against each other.
"""
import itertools

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from hypothesis.extra.numpy import arrays

from freecad.quadpatch.core.paper import rectangles as dissect
from freecad.quadpatch.core.paper.rectangles import greedy_rectangles

SETTINGS = settings(deadline=None, max_examples=150)


# ------------------------------------------------------------ references


def paper_greedy(mask):
    """Section 3.3 word for word: for every quad as upper-left corner, every
    width up to its longest line, the number of lines below with that width;
    take the patch with most quads (ties: first corner in row-major order,
    then the wider), remove it, repeat."""
    m = np.array(mask, dtype=bool)
    rows, cols = m.shape
    out = []
    while m.any():
        best = None
        for r in range(rows):
            for c in range(cols):
                if not m[r, c]:
                    continue
                run = 0
                while c + run < cols and m[r, c + run]:
                    run += 1
                for w in range(run, 0, -1):
                    h = 0
                    while r + h < rows and m[r + h, c:c + w].all():
                        h += 1
                    key = (-h * w, r, c, -w)
                    if best is None or key < best[0]:
                        best = (key, (r, c, h, w))
        r, c, h, w = best[1]
        m[r:r + h, c:c + w] = False
        out.append(best[1])
    return out


def assert_partition(mask, rects):
    m = np.asarray(mask, dtype=bool)
    cover = np.zeros(m.shape, dtype=int)
    for rect in rects:
        r, c, h, w = rect
        assert all(type(x) is int for x in rect), rect
        assert h >= 1 and w >= 1 and r >= 0 and c >= 0, rect
        assert r + h <= m.shape[0] and c + w <= m.shape[1], rect
        cover[r:r + h, c:c + w] += 1
    assert (cover <= 1).all(), "rectangles overlap"
    assert (cover == m).all(), "rectangles do not cover exactly the True cells"


def assert_largest_first(rects):
    areas = [h * w for _, _, h, w in rects]
    assert areas == sorted(areas, reverse=True)


# ------------------------------------------------------------ masks


def masks(max_side):
    """Random masks of every density: scattered cells, pieces, holes, pinches."""
    return st.integers(1, max_side).flatmap(
        lambda rows: st.integers(1, max_side).flatmap(
            lambda cols: arrays(np.bool_, (rows, cols))))


@st.composite
def blobs(draw, side=40):
    """Unions of rectangles with rectangular holes: large, polygon-like masks."""
    rows = draw(st.integers(21, side))  # big enough to be worth numpy
    cols = draw(st.integers(21, side))
    m = np.zeros((rows, cols), dtype=bool)
    for value, n in ((True, draw(st.integers(1, 8))), (False, draw(st.integers(0, 6)))):
        for _ in range(n):
            r = draw(st.integers(0, rows - 1))
            c = draw(st.integers(0, cols - 1))
            m[r:r + draw(st.integers(1, rows)), c:c + draw(st.integers(1, cols))] = value
    flips = draw(st.lists(st.tuples(st.integers(0, rows - 1), st.integers(0, cols - 1)), max_size=30))
    for r, c in flips:
        m[r, c] = not m[r, c]
    return m


def noise_blob(n, seed, smooth=6.0):
    """Smoothed noise, thresholded: ragged outlines, holes, several pieces."""
    rng = np.random.default_rng(seed)
    f = np.fft.fft2(rng.standard_normal((n, n)))
    k = np.fft.fftfreq(n)
    f *= np.exp(-(k[:, None] ** 2 + k[None, :] ** 2) * smooth ** 2 * 20)
    return np.real(np.fft.ifft2(f)) > 0


# Fig. 9 of the paper in spirit: the largest rectangle (the 7x2 column)
# splits the bar of the T in two, so greedy needs 3 where 2 suffice.
T_SHAPE = np.zeros((7, 6), dtype=bool)
T_SHAPE[0:2, :] = True
T_SHAPE[:, 2:4] = True


# ------------------------------------------------------------ greedy


def test_greedy_is_not_optimal_on_the_fig9_case():
    # Two rectangles would do: (0, 0, 2, 6) and (2, 2, 5, 2).
    assert greedy_rectangles(T_SHAPE) == [(0, 2, 7, 2), (0, 0, 2, 2), (0, 4, 2, 2)]


def test_greedy_ties_go_to_the_first_corner_then_the_wider():
    # Three dominoes tie; the one at the first corner in row-major order is
    # taken (the vertical one at (0, 1) would leave two single cells).
    m = np.array([[1, 1, 0],
                  [0, 1, 1]], dtype=bool)
    assert greedy_rectangles(m) == [(0, 0, 1, 2), (1, 1, 1, 2)]
    # Same corner, same area: the wider one.
    m = np.array([[1, 1],
                  [1, 0]], dtype=bool)
    assert greedy_rectangles(m) == [(0, 0, 1, 2), (1, 0, 1, 1)]


@SETTINGS
@given(masks(9))
def test_greedy_is_the_papers_procedure(mask):
    got = greedy_rectangles(mask)
    assert got == paper_greedy(mask)
    assert_partition(mask, got)


@SETTINGS
@given(blobs())
def test_greedy_large_path_equals_small_path(mask):
    fast = dissect._greedy_large(mask)
    assert fast == dissect._greedy_small(mask.tolist())
    assert_partition(mask, fast)
    assert_largest_first(fast)
    assert greedy_rectangles(mask) == fast


def test_greedy_on_ragged_noise_blobs():
    for seed in range(3):
        m = noise_blob(120, seed)
        got = greedy_rectangles(m)
        assert_partition(m, got)
        assert_largest_first(got)
        assert got[0][2] * got[0][3] == max(h * w for _, _, h, w in dissect._maximal_rectangles(m).tolist())


def test_maximal_rectangles_are_all_of_them():
    rng = np.random.default_rng(7)
    for _ in range(200):
        m = rng.random(tuple(rng.integers(1, 7, 2))) < 0.7
        expect = set()
        rows, cols = m.shape
        for r, c in itertools.product(range(rows), range(cols)):
            for h, w in itertools.product(range(1, rows - r + 1), range(1, cols - c + 1)):
                if not m[r:r + h, c:c + w].all():
                    continue
                grow = [m[r - 1, c:c + w].all() if r else False,
                        m[r + h, c:c + w].all() if r + h < rows else False,
                        m[r:r + h, c - 1].all() if c else False,
                        m[r:r + h, c + w].all() if c + w < cols else False]
                if not any(grow):
                    expect.add((r, c, h, w))
        got = [tuple(x) for x in dissect._maximal_rectangles(m).tolist()]
        assert len(got) == len(set(got))
        assert set(got) == expect
        seeds, cells = dissect._maximal_rectangles_py(m.tolist())
        assert sorted(seeds) == sorted(got)
        assert cells == m.sum()


# ------------------------------------------------------------ contract


@pytest.mark.parametrize("fn", [greedy_rectangles])
@pytest.mark.parametrize("shape", [(0, 0), (3, 0), (0, 4), (5, 5), (30, 40)])
def test_empty_mask_gives_no_rectangles(fn, shape):
    assert fn(np.zeros(shape, dtype=bool)) == []


@pytest.mark.parametrize("fn", [greedy_rectangles])
def test_same_answer_for_lists_and_0_1_numbers_and_input_untouched(fn):
    m = noise_blob(40, 1)
    keep = m.copy()
    want = fn(m)
    assert (m == keep).all()
    assert fn(m.tolist()) == want
    assert fn(m.astype(np.uint8)) == want
    assert fn(m.astype(float)) == want
    assert fn(np.asfortranarray(m)) == want
    assert fn(m) == want


@pytest.mark.parametrize("fn", [greedy_rectangles])
def test_coordinates_are_in_the_callers_frame(fn):
    # A few quads far inside a large empty frame take the cropped fast path.
    small = np.array([[1, 1, 0], [1, 1, 1]], dtype=bool)
    big = np.zeros((60, 70), dtype=bool)
    big[41:43, 17:20] = small
    assert fn(big) == [(r + 41, c + 17, h, w) for r, c, h, w in fn(small)]
    assert_partition(big, fn(big))


@pytest.mark.parametrize("fn", [greedy_rectangles])
@pytest.mark.parametrize("bad", [
    np.ones(5, dtype=bool),
    np.ones((2, 2, 2), dtype=bool),
    np.array([[0, 2], [1, 1]]),
    np.array([[0.5, 1.0]]),
    np.array([[np.nan, 1.0]]),
    np.array([["a", "b"]]),
    [[1, 0], [1]],
    True,
])
def test_bad_masks_raise_value_error(fn, bad):
    with pytest.raises(ValueError, match="mask must"):
        fn(bad)
