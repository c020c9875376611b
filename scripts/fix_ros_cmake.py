"""Rewrite the build-host paths that the ROS 2 Jazzy wheels hard-code in their CMake exports.

The wheels were built under /opt/python/cp311-cp311; their exported CMake files name that
interpreter's include dirs, which do not exist here, so every rosidl Python typesupport build
fails. We point them at this interpreter's include dir and numpy's. Idempotent.
"""
import pathlib
import sys
import sysconfig

import numpy

BUILD_PYTHON = "/opt/python/cp311-cp311"
REPLACEMENTS = (
    (f"{BUILD_PYTHON}/include/python3.11", sysconfig.get_paths()["include"]),
    (f"{BUILD_PYTHON}/lib/python3.11/site-packages/numpy/_core/include", numpy.get_include()),
)


def main() -> int:
    share = pathlib.Path(sys.prefix) / "share"
    changed = 0
    for path in share.glob("*/cmake/*.cmake"):
        text = path.read_text()
        if BUILD_PYTHON not in text:
            continue
        new = text
        for old, repl in REPLACEMENTS:
            new = new.replace(old, repl)
        if new != text:
            path.write_text(new)
            changed += 1
    print(f"fix_ros_cmake: rewrote {changed} CMake files under {share}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
