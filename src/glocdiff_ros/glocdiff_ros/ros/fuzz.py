"""Malformed messages of any ROS message type, for attacking a running graph.

Every field is walked through the type's rosidl description (SLOT_TYPES): floats take NaN,
inf, huge and tiny values; integers their extremes; strings empty, huge, control and non-ASCII
characters; frame ids none of the graph's frames; stamps far in the past and future (and
nanoseconds past a second); sequences empty, huge, or not the size their neighbours claim
(an Image whose data is not height x step); images wrong encodings. Seeded: the same seed
gives the same messages."""
from __future__ import annotations

import array
import math

import numpy as np
from rosidl_parser.definition import (AbstractNestedType, AbstractSequence, AbstractString, Array, BasicType,
                                      BoundedSequence, NamespacedType)

_INT_RANGES = {"int8": (-2 ** 7, 2 ** 7 - 1), "uint8": (0, 255), "char": (0, 255), "octet": (0, 255),
               "byte": (0, 255), "int16": (-2 ** 15, 2 ** 15 - 1), "uint16": (0, 2 ** 16 - 1),
               "int32": (-2 ** 31, 2 ** 31 - 1), "uint32": (0, 2 ** 32 - 1), "int64": (-2 ** 63, 2 ** 63 - 1),
               "uint64": (0, 2 ** 64 - 1)}
_FLOAT32_MAX = 3.4028234663852886e38
FRAMES = ("", "nowhere", "map ", "Map", "base_link/", "x" * 300, "odom\x00")   # none of the graph's
ENCODINGS = ("", "bgr8", "rgba8", "mono8", "mono16", "32FC1", "16UC1", "yuv422", "jpeg", "rgb8\n", "nonsense")
STRINGS = ("", "\x00", "\x1b[2J", "é" * 40, "x" * 100_000, "../../etc/passwd", "%s%s%n", "rgb8", "map")


def _pick(rng, seq):
    return seq[int(rng.integers(len(seq)))]


class MessageFuzzer:
    """fuzzer.message(MsgType) -> a malformed instance; `huge` is the largest sequence made
    (bytes for byte fields), `huge_share` how often a sequence is that long; `real_frames`
    (the graph's own frame ids) are used in `real_frame_share` of frame ids, so that what a
    frame check lets through meets hostile content too."""

    def __init__(self, seed: int = 0, huge: int = 1 << 20, huge_share: float = 0.02, real_frames=(),
                 real_frame_share: float = 0.3):
        self.rng = np.random.default_rng(seed)
        self.huge, self.huge_share = int(huge), float(huge_share)
        self.real_frames, self.real_frame_share = tuple(real_frames), float(real_frame_share)

    # -- values ----------------------------------------------------------------------------
    def float_value(self, single: bool = False) -> float:
        r = self.rng
        big = _FLOAT32_MAX if single else 1.7976931348623157e308
        return float(_pick(r, (math.nan, math.inf, -math.inf, big, -big, 0.0, -0.0, 5e-324 if not single else 1e-45,
                               1e9, -1e9, float(r.normal(0.0, 1.0)), float(r.normal(0.0, 1000.0)))))

    def int_value(self, kind: str) -> int:
        lo, hi = _INT_RANGES[kind]
        r = self.rng
        return int(_pick(r, (lo, hi, 0, 1, hi - 1, lo + 1, int(r.integers(lo, hi, endpoint=True, dtype=np.uint64
                                                                           if lo == 0 else np.int64)))))

    def length(self, claimed: int | None = None) -> int:
        r = self.rng
        if r.random() < self.huge_share:
            return self.huge
        options = [0, 1, 2, 3, 7, 360, int(r.integers(0, 4096))]
        if claimed is not None:
            options += [max(0, claimed - 1), claimed + 1, claimed // 2]
        return int(_pick(r, options))

    def string_value(self, name: str) -> str:
        if name == "frame_id" or name.endswith("frame_id"):
            if self.real_frames and self.rng.random() < self.real_frame_share:
                return _pick(self.rng, self.real_frames)
            return _pick(self.rng, FRAMES)
        if name == "encoding":
            return _pick(self.rng, ENCODINGS)
        return _pick(self.rng, STRINGS)

    # -- messages --------------------------------------------------------------------------
    def message(self, msg_type, depth: int = 0):
        msg = msg_type()
        fields = list(msg_type.get_fields_and_field_types())
        for name, slot in zip(fields, msg_type.SLOT_TYPES):
            try:
                setattr(msg, name, self.value(slot, name, depth))
            except (AssertionError, TypeError, ValueError, OverflowError):
                pass                                  # rclpy refused the value: the default stays
        self._stamp(msg)
        self._inconsistent_image(msg)
        return msg

    def value(self, slot, name: str, depth: int):
        if isinstance(slot, BasicType):
            return self._basic(slot.typename)
        if isinstance(slot, AbstractString):
            return self.string_value(name)
        if isinstance(slot, NamespacedType):
            return self.message(_import(slot), depth + 1) if depth < 4 else _import(slot)()
        if isinstance(slot, AbstractNestedType):
            if isinstance(slot, Array):
                n = slot.size
            else:
                n = self.length()
                if isinstance(slot, BoundedSequence):
                    n = min(n, slot.maximum_size)
                if depth > 1 or isinstance(slot.value_type, NamespacedType):
                    n = min(n, 64)                    # nested messages: a few, not a million
            return self._sequence(slot.value_type, name, n, depth, isinstance(slot, AbstractSequence))
        raise TypeError(f"no fuzzing for {slot}")

    def _basic(self, kind: str):
        if kind in ("float", "double", "long double"):
            return self.float_value(single=kind == "float")
        if kind == "boolean":
            return bool(self.rng.random() < 0.5)
        if kind in ("octet", "byte"):
            return bytes([int(self.rng.integers(256))])
        if kind in ("char",):
            return int(self.rng.integers(256))
        return self.int_value(kind)

    def _sequence(self, value_type, name, n, depth, sequence):
        if isinstance(value_type, BasicType):
            kind = value_type.typename
            if kind in ("uint8", "octet", "byte", "char"):
                data = self.rng.integers(0, 256, n, dtype=np.uint8)
                if kind in ("octet", "byte"):
                    return [bytes([b]) for b in data[:4096]] if not sequence else data.tobytes()
                return array.array("B", data.tobytes()) if sequence else data.tolist()
            if kind in ("float", "double"):
                k = min(n, 4096)                     # hostile values, then repeated
                base = [self.float_value(single=kind == "float") for _ in range(k)]
                vals = (base * (n // max(k, 1) + 1))[:n]
                return array.array("f" if kind == "float" else "d", vals) if sequence else vals
            if kind == "boolean":
                return [bool(b) for b in self.rng.integers(0, 2, n)]
            vals = [self.int_value(kind) for _ in range(min(n, 4096))]
            vals = (vals * (n // max(len(vals), 1) + 1))[:n]
            code = {"int8": "b", "uint8": "B", "int16": "h", "uint16": "H", "int32": "i", "uint32": "I",
                    "int64": "q", "uint64": "Q"}[kind]
            return array.array(code, vals) if sequence else vals
        if isinstance(value_type, AbstractString):
            return [self.string_value(name) for _ in range(min(n, 256))]
        return [self.message(_import(value_type), depth + 1) for _ in range(n)]

    def _stamp(self, msg):
        """Stamps far in the past or future, nanoseconds past a second, or now-ish zero."""
        header = getattr(msg, "header", None)
        if header is None or not hasattr(header, "stamp"):
            return
        r = self.rng
        header.stamp.sec = int(_pick(r, (0, 1, -1, 2 ** 31 - 1, -2 ** 31, int(r.integers(0, 2 ** 31 - 1)))))
        header.stamp.nanosec = int(_pick(r, (0, 999_999_999, 1_000_000_000, 2 ** 32 - 1)))

    def _inconsistent_image(self, msg):
        """An Image's data that is not height x step, or a size that cannot be (0, 100000)."""
        if not all(hasattr(msg, a) for a in ("height", "width", "step", "data", "encoding")):
            return
        r = self.rng
        msg.height, msg.width = int(_pick(r, (0, 1, 96, 100_000, 2 ** 32 - 1))), int(_pick(r, (0, 1, 96, 100_000)))
        msg.step = int(_pick(r, (0, msg.width, 3 * msg.width % 2 ** 32, 2 ** 32 - 1)))
        msg.data = array.array("B", self.rng.integers(0, 256, self.length(96 * 96 * 3), dtype=np.uint8).tobytes())


def _import(slot: NamespacedType):
    import importlib

    module = importlib.import_module(".".join(slot.namespaces))
    return getattr(module, slot.name)


def twist_key(msg) -> tuple:
    """A Twist's six numbers as a hashable key that tells NaNs apart from nothing."""
    return tuple(repr(float(v)) for v in (msg.linear.x, msg.linear.y, msg.linear.z,
                                         msg.angular.x, msg.angular.y, msg.angular.z))
