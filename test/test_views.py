"""The RViz and Foxglove views parse, and show only topics that the package's nodes publish
(or, for RViz's tools, subscribe to): a renamed topic breaks this test, not the user's screen."""
import json
import re
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
NODES = ROOT / "src" / "glocdiff_ros" / "glocdiff_ros" / "nodes"


def _topics(call):
    found = set()
    for path in NODES.glob("*.py"):
        found |= set(re.findall(rf"{call}\(\s*[^,]+,\s*\"(/[^\"]+)\"", path.read_text()))
    return found


def _values(node, key):
    if isinstance(node, dict):
        for k, v in node.items():
            if k == key and isinstance(v, str):
                yield v
            yield from _values(v, key)
    elif isinstance(node, list):
        for v in node:
            yield from _values(v, key)


def test_rviz_config_parses_and_names_published_topics():
    doc = yaml.safe_load((ROOT / "params" / "glocdiff.rviz").read_text())
    manager = doc["Visualization Manager"]
    assert manager["Global Options"]["Fixed Frame"] == "map"
    shown = {d["Topic"]["Value"] for d in manager["Displays"] if "Topic" in d}
    assert {"/floorplan", "/glocdiff/markers", "/localization/pose", "/plan", "/glocdiff/image"} <= shown
    assert shown <= _topics("create_publisher"), shown - _topics("create_publisher")
    tools = {t["Topic"]["Value"] for t in manager["Tools"]}
    assert tools <= _topics("create_subscription"), tools - _topics("create_subscription")


def test_foxglove_layout_parses_and_names_published_topics():
    layout = json.loads((ROOT / "params" / "glocdiff.foxglove.json").read_text())
    panels = layout["configById"]
    placed = set(re.findall(r"[A-Za-z0-9]+![a-z]+", json.dumps(layout["layout"])))
    assert placed == set(panels)                                   # every panel placed, none dangling
    topics = set(panels["3D!map"]["topics"]) | set(_values(panels, "imageTopic")) | set(_values(panels, "topicPath"))
    topics |= {p["value"].split(".")[0] for p in panels["Plot!speeds"]["paths"]}
    assert "/glocdiff/markers" in topics
    assert topics <= _topics("create_publisher"), topics - _topics("create_publisher")
