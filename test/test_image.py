"""Camera frames to the model's input: the field-of-view crop from a camera's intrinsics, and
a camera that cannot give the model's view refused by name."""
import numpy as np
import pytest

from glocdiff_ros.core.errors import GlocDiffError
from glocdiff_ros.core.image import fov_crop_box, prepare_image


def test_a_wide_camera_is_cropped_to_the_models_90_degrees_around_its_axis():
    # 640x480, fx = fy = 200: 116 x 100 degrees; 90 degrees is 2 * 200 px wide, square
    assert fov_crop_box(640, 480, 200.0, 200.0, 320.0, 240.0, 90.0) == (120, 40, 520, 440)
    # an off-centre principal point moves the crop with it
    assert fov_crop_box(640, 480, 200.0, 200.0, 300.0, 250.0, 90.0) == (100, 50, 500, 450)
    # non-square pixels: the crop covers the same angle both ways
    x0, y0, x1, y1 = fov_crop_box(640, 480, 200.0, 150.0, 320.0, 240.0, 90.0)
    assert (x1 - x0, y1 - y0) == (400, 300)


def test_a_camera_that_sees_less_than_the_model_is_refused_naming_both():
    # the usual 4:3 webcam at 90 degrees horizontal sees 73.7 degrees vertically
    with pytest.raises(GlocDiffError, match=r"sees 90.0 x 73.7 degrees .* needs 90.0 x 90.0"):
        fov_crop_box(640, 480, 320.0, 320.0, 320.0, 240.0, 90.0)
    with pytest.raises(GlocDiffError, match="fx, fy > 0"):
        fov_crop_box(640, 480, 0.0, 320.0, 320.0, 240.0, 90.0)
    with pytest.raises(GlocDiffError, match="fx, fy > 0"):
        fov_crop_box(640, 480, float("nan"), 320.0, 320.0, 240.0, 90.0)


def test_prepare_image_takes_the_box_then_resizes():
    img = np.zeros((480, 640, 3), np.uint8)
    img[40:440, 120:520] = 200                      # the box is bright, the rest dark
    out = prepare_image(img, 96, 96, (120, 40, 520, 440))
    assert out.shape == (96, 96, 3) and out.min() == 200
    centre = prepare_image(img, 96, 96)             # without a box: the centre square, dark at its sides
    assert centre.min() == 0
    with pytest.raises(GlocDiffError, match="smaller than its camera_info's crop"):
        prepare_image(img[:100], 96, 96, (120, 40, 520, 440))


def test_floor_points_project_where_a_level_pinhole_sees_them():
    from glocdiff_ros.core.image import project_ground

    mount = (0.108, 0.0, 0.45)
    pts = [(1.108, 0.0), (1.108, 0.5), (2.108, 0.0), (0.0, 0.0), (1.108, 5.0)]
    uv, inside = project_ground(pts, 96, 96, 90.0, mount)
    f = 48.0                                            # 96 px over 90 degrees
    assert np.allclose(uv[0], (48.0, 48.0 + f * 0.45))  # 1 m ahead on the floor: below the centre
    assert np.isclose(uv[1, 0], 48.0 - f * 0.5)         # to the left: left in the image
    assert uv[2, 1] < uv[0, 1]                          # farther: nearer the horizon
    assert inside.tolist() == [True, True, True, False, False]   # behind the lens; out of the view
