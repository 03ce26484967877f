import numpy as np
import pytest

from acejax.perception import regions as R


def test_cell_bounds_row_major_from_top_left():
    assert R.cell_bounds(0, 90, 60) == (0, 0, 30, 20)
    assert R.cell_bounds(2, 90, 60) == (60, 0, 90, 20)
    assert R.cell_bounds(4, 90, 60) == (30, 20, 60, 40)
    assert R.cell_bounds(6, 90, 60) == (0, 40, 30, 60)
    assert R.cell_bounds(8, 90, 60) == (60, 40, 90, 60)


def test_cells_tile_the_image_exactly():
    w, h = 100, 71
    cover = np.zeros((h, w), int)
    for c in range(9):
        x0, y0, x1, y1 = R.cell_bounds(c, w, h)
        cover[y0:y1, x0:x1] += 1
    assert (cover == 1).all()


@pytest.mark.parametrize("bad", [-1, 9, 2.0])
def test_bad_cell_is_rejected(bad):
    with pytest.raises(ValueError):
        R.cell_bounds(bad, 90, 90)


def test_crop_plus_is_twice_the_cell_and_stays_inside():
    # Centre cell of a 90x90 image: cell [30, 60), window 60 wide centred on 45.
    assert R.crop_plus_bounds(4, 90, 90) == (15, 15, 75, 75)
    # Corner cell: the 60x60 window is shifted inward, keeping its size.
    assert R.crop_plus_bounds(0, 90, 90) == (0, 0, 60, 60)
    assert R.crop_plus_bounds(8, 90, 90) == (30, 30, 90, 90)
    img = np.arange(90 * 90 * 3, dtype=np.uint8).reshape(90, 90, 3)
    c = R.crop_plus(img, 8)
    assert c.shape == (60, 60, 3)
    np.testing.assert_array_equal(c, img[30:90, 30:90])


def test_crop_plus_contains_its_cell():
    for c in range(9):
        x0, y0, x1, y1 = R.cell_bounds(c, 128, 96)
        X0, Y0, X1, Y1 = R.crop_plus_bounds(c, 128, 96)
        assert X0 <= x0 and Y0 <= y0 and X1 >= x1 and Y1 >= y1


def test_cell_point_to_image_hand_values():
    u, v = R.cell_point_to_image(5, 0.5, 0.25)  # row 1, col 2
    assert u == pytest.approx((2 + 0.5) / 3)
    assert v == pytest.approx((1 + 0.25) / 3)
    u, v = R.cell_point_to_image(np.array([0, 8]), np.array([0.0, 1.0]), np.array([0.0, 1.0]))
    np.testing.assert_allclose(u, [0.0, 1.0])
    np.testing.assert_allclose(v, [0.0, 1.0])


def test_point_stays_in_its_cell_round_trip():
    rng = np.random.default_rng(0)
    cells = rng.integers(0, 9, 200)
    x, y = rng.uniform(0.01, 0.99, 200), rng.uniform(0.01, 0.99, 200)
    u, v = R.cell_point_to_image(cells, x, y)
    np.testing.assert_array_equal(R.image_point_cell(u, v), cells)


def test_box_center():
    assert R.box_center([0.2, 0.4, 0.6, 0.8]) == pytest.approx((0.4, 0.6))
