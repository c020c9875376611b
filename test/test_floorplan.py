"""Floor plan I/O in the Nav2 map_server format, and every bad input named."""
import cv2
import numpy as np
import pytest
import yaml

from glocdiff_ros.core.errors import FloorPlanError
from glocdiff_ros.core.floorplan import load_floorplan, save_floorplan
from worlds import three_rooms


def write_map(tmp_path, img, **keys):
    cv2.imwrite(str(tmp_path / "map.pgm"), img)
    doc = {"image": "map.pgm", "resolution": 0.05, "origin": [0.0, 0.0, 0.0], "negate": 0,
           "occupied_thresh": 0.65, "free_thresh": 0.25}
    doc.update(keys)
    doc = {k: v for k, v in doc.items() if v is not None}
    (tmp_path / "map.yaml").write_text(yaml.safe_dump(doc))
    return tmp_path / "map.yaml"


def test_trinary_map_loads_as_nav2_does(tmp_path):
    img = np.full((4, 5), 254, np.uint8)
    img[0, 0] = 0      # top-left: occupied, and it is the highest row of the grid
    img[3, 4] = 205    # bottom-right: unknown (map_saver's value; free_thresh 0.196 as ROS maps use)
    plan = load_floorplan(write_map(tmp_path, img, free_thresh=0.196))
    assert plan.grid.shape == (4, 5)
    assert plan.grid[3, 0] == 100          # flipped: image top = last grid row
    assert plan.grid[0, 4] == -1
    assert (plan.grid == 0).sum() == 18


def test_negate_and_scale_and_raw_modes(tmp_path):
    img = np.array([[0, 128, 255]], np.uint8)
    neg = load_floorplan(write_map(tmp_path, img, negate=1))
    assert list(neg.grid[0]) == [0, -1, 100]
    scale = load_floorplan(write_map(tmp_path, img, mode="scale"))
    occ = 1 - 128 / 255
    assert list(scale.grid[0]) == [100, round(99 * (occ - 0.25) / 0.4), 0]
    raw = load_floorplan(write_map(tmp_path, np.array([[0, 50, 255]], np.uint8), mode="raw"))
    assert list(raw.grid[0]) == [0, 50, -1]


def test_png_with_colour_loads(tmp_path):
    img = np.full((3, 3, 3), 254, np.uint8)
    img[1, 1] = (0, 0, 0)
    cv2.imwrite(str(tmp_path / "m.png"), img)
    (tmp_path / "m.yaml").write_text(yaml.safe_dump({"image": "m.png", "resolution": 0.1, "origin": [1, 2, 0]}))
    plan = load_floorplan(tmp_path / "m.yaml")
    assert plan.grid[1, 1] == 100 and (plan.grid == 0).sum() == 8
    assert plan.origin == (1.0, 2.0, 0.0)


def test_save_then_load_round_trips(tmp_path):
    plan = three_rooms()
    plan.grid[5, 5] = -1  # unknown survives the round trip
    for fmt in ("png", "pgm"):
        path = save_floorplan(plan, tmp_path / f"plan_{fmt}.yaml", image_format=fmt)
        back = load_floorplan(path)
        assert np.array_equal(back.grid, plan.grid)
        assert back.resolution == plan.resolution and back.origin == plan.origin


@pytest.mark.parametrize("keys, message", [
    ({"image": None}, "missing required key 'image'"),
    ({"resolution": None}, "missing required key 'resolution'"),
    ({"origin": None}, "missing required key 'origin'"),
    ({"resolution": "fine"}, "'resolution' must be a float"),
    ({"resolution": 0.0}, "'resolution' must be > 0"),
    ({"resolution": -0.05}, "'resolution' must be > 0"),
    ({"origin": [0, 0]}, r"'origin' must be \[x, y, yaw\]"),
    ({"origin": ["a", 0, 0]}, "'origin' must hold three numbers"),
    ({"mode": "fancy"}, "unknown 'mode' 'fancy'"),
    ({"negate": 2}, "'negate' must be 0 or 1"),
    ({"free_thresh": 0.9}, "need 0 <= free_thresh < occupied_thresh"),
    ({"image": "nope.pgm"}, "'image' file not found"),
])
def test_bad_map_yaml_names_the_file_and_field(tmp_path, keys, message):
    path = write_map(tmp_path, np.full((4, 4), 254, np.uint8), **keys)
    with pytest.raises(FloorPlanError, match=message) as e:
        load_floorplan(path)
    assert str(path) in str(e.value)


def test_missing_yaml_and_broken_yaml_and_undecodable_image(tmp_path):
    with pytest.raises(FloorPlanError, match="map YAML not found"):
        load_floorplan(tmp_path / "absent.yaml")
    (tmp_path / "bad.yaml").write_text("image: [unclosed\n")
    with pytest.raises(FloorPlanError, match="not valid YAML"):
        load_floorplan(tmp_path / "bad.yaml")
    (tmp_path / "list.yaml").write_text("- 1\n- 2\n")
    with pytest.raises(FloorPlanError, match="expected a mapping"):
        load_floorplan(tmp_path / "list.yaml")
    (tmp_path / "junk.png").write_bytes(b"not an image at all")
    (tmp_path / "j.yaml").write_text(yaml.safe_dump({"image": "junk.png", "resolution": 0.1, "origin": [0, 0, 0]}))
    with pytest.raises(FloorPlanError, match="could not be decoded"):
        load_floorplan(tmp_path / "j.yaml")


def test_map_without_free_cell_is_refused(tmp_path):
    with pytest.raises(FloorPlanError, match="no free cell"):
        load_floorplan(write_map(tmp_path, np.zeros((4, 4), np.uint8)))


def test_image_outside_the_maps_folder_is_refused(tmp_path):
    (tmp_path / "maps").mkdir()
    outside = write_map(tmp_path, np.full((20, 20), 254, np.uint8))          # tmp_path/map.pgm
    for image in ("../map.pgm", str(tmp_path / "map.pgm"), "/etc/passwd"):
        doc = yaml.safe_load(outside.read_text())
        doc["image"] = image
        (tmp_path / "maps" / "map.yaml").write_text(yaml.safe_dump(doc))
        with pytest.raises(FloorPlanError, match="is outside the map's folder"):
            load_floorplan(tmp_path / "maps" / "map.yaml")
    (tmp_path / "maps" / "link.pgm").symlink_to(tmp_path / "map.pgm")      # a link out is out too
    doc["image"] = "link.pgm"
    (tmp_path / "maps" / "map.yaml").write_text(yaml.safe_dump(doc))
    with pytest.raises(FloorPlanError, match="is outside the map's folder"):
        load_floorplan(tmp_path / "maps" / "map.yaml")


@pytest.mark.parametrize("header", [
    b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR" + (100000).to_bytes(4, "big") * 2 + b"\x08\x00\x00\x00\x00",
    b"P5\n# a comment\n100000 100000\n255\n"], ids=["png", "pgm"])
def test_a_header_claiming_100000_by_100000_cells_is_refused_unread(tmp_path, header):
    path = write_map(tmp_path, np.full((20, 20), 254, np.uint8))
    (tmp_path / "map.pgm").write_bytes(header + b"\x00" * 64)
    with pytest.raises(FloorPlanError, match="100000x100000 cells, more than"):
        load_floorplan(path)


def test_image_too_large_is_refused_before_decoding(tmp_path):
    path = write_map(tmp_path, np.full((200, 300), 254, np.uint8))
    with pytest.raises(FloorPlanError, match="300x200 cells, more than the 10000"):
        load_floorplan(path, max_cells=10_000)
