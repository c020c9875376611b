"""Per-episode logs: one JSON line per episode in <out>/<method>.jsonl, its pose trace in
<method>.traces.jsonl (only the plots read it), each row stamped with the protocol version of
the loop that ran it."""
from __future__ import annotations

import json
import os
from pathlib import Path

def load_rows(path):
    if not Path(path).exists():
        return []
    return [json.loads(line) for line in Path(path).read_text().splitlines() if line.strip()]


def drop_unfinished_line(path) -> bool:
    """A run killed mid-write can leave a log's last line unfinished: cut it, so that the
    scene runs again and the next episode is not appended onto half a line."""
    path = Path(path)
    if not path.exists() or path.stat().st_size == 0:
        return False
    with open(path, "r+b") as f:
        f.seek(-1, os.SEEK_END)
        if f.read(1) == b"\n":                  # the usual case: nothing more is read
            return False
        f.seek(0)
        f.truncate(f.read().rfind(b"\n") + 1)
    return True


def traces_path(path) -> Path:
    """<method>.jsonl -> <method>.traces.jsonl: the bulky pose traces apart, so that the
    episodes' log stays small enough to commit (the traces are git-ignored)."""
    path = Path(path)
    return path.with_name(path.stem + ".traces.jsonl")


def load_traces(path, rows) -> dict:
    """(scene, episode) -> pose trace, from the side file of the log at path, or from its
    `rows` logged before the split."""
    traces = {(r["scene"], r["episode"]): r["trace"] for r in rows if "trace" in r}
    traces.update({(r["scene"], r["episode"]): r["trace"] for r in load_rows(traces_path(path))})
    return traces


def episode_result(row):
    """A logged episode as the metrics read it."""
    from glocdiff_ros.benchmark.episode import EpisodeResult

    return EpisodeResult(row["success"], row["path_length"], row["collisions"], row["time"], row["geodesic"],
                         row["final_distance"], row["blocked"], row["latency_ms"])




# The loop a row's episodes ran on. A log holds one version only; an older log stays readable
# (its table row says which version) and is never appended to by a newer loop.
PROTOCOL = 2
PROTOCOLS = {
    1: "the evaluator's own loop: control at 10 Hz, a prediction every 0.4 s, the recovery turn "
       "checked each physics step",
    2: "the nodes' loop (core.loop) with params/: camera at 10 Hz, a prediction on every 0.2 s "
       "context frame, control at 20 Hz, a plan followed only until waypoint_timeout",
}


def protocol_of(row) -> int:
    """A logged episode's protocol version (rows logged before versions were: 1)."""
    return int(row.get("protocol", 1))
