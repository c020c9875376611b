"""Table I (Markdown and CSV) and the paired comparisons, from the per-episode logs."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from glocdiff_ros.benchmark.logs import PROTOCOL, PROTOCOLS, episode_result, load_rows, protocol_of
from glocdiff_ros.benchmark.metrics import paired_collisions, paired_comparison, summarise
from glocdiff_ros.benchmark.methods import METHODS

def comparison(out_dir, a, b):
    """`--compare a,b`: a minus b, paired on the episodes both rows of out_dir hold -> Markdown."""
    logged = {m: load_rows(Path(out_dir) / f"{m}.jsonl") for m in (a, b)}
    rows = {m: {(r["scene"], r["episode"]): episode_result(r) for r in logged[m]} for m in (a, b)}
    loops = {m: max((protocol_of(r) for r in logged[m]), default=PROTOCOL) for m in (a, b)}
    for m in (a, b):
        if not rows[m]:
            raise SystemExit(f"eval: --compare: {Path(out_dir) / f'{m}.jsonl'} holds no episodes")
    try:
        diffs = paired_comparison(rows[a], rows[b])
    except ValueError:
        raise SystemExit(f"eval: --compare: {a} and {b} share no episode in {out_dir}") from None
    la, lb = (METHODS[m].label if m in METHODS else m for m in (a, b))
    lines = [f"a = {la}, b = {lb}: a minus b on {diffs[0]['episodes']} shared episodes in {diffs[0]['scenes']} "
             "scenes; 95% intervals from resampling scenes", "",
             "| tau_c | SR a-b | SR 95% | SPL a-b | SPL 95% | reached by a only | by b only |", "|" + "---|" * 7]
    if loops[a] != loops[b]:
        lines[1:1] = ["", f"Note: a ran on loop v{loops[a]}, b on loop v{loops[b]}: the difference is of the loop "
                          "as well as of the method."]
    note = simulator_note(logged[a], logged[b], set(rows[a]) & set(rows[b]))
    if note:
        lines[1:1] = ["", note]
    for d in diffs:
        lines.append(f"| {d['tau_c']} | {d['SR']:+.1f} | [{d['SR_low']:+.1f}, {d['SR_high']:+.1f}] | "
                     f"{d['SPL']:+.1f} | [{d['SPL_low']:+.1f}, {d['SPL_high']:+.1f}] | {d['a_only']} | {d['b_only']} |")
    c, c_low, c_high = paired_collisions(rows[a], rows[b])
    lines += ["", f"Collisions an episode, a - b: {c:+.2f} (95%: {c_low:+.2f} to {c_high:+.2f})"]
    text = "\n".join(lines) + "\n"
    (Path(out_dir) / f"compare_{a}_vs_{b}.md").write_text(text)
    return text


def simulator_note(a_rows, b_rows, shared) -> str:
    """A line for a comparison whose shared episodes ran on simulators that differ, or may (one
    side's rows predate the simulator digest); '' when both sides' digests agree or neither has any."""
    def digests(rows):
        return {r.get("simulator") or "unrecorded" for r in rows if (r["scene"], r["episode"]) in shared}

    da, db = digests(a_rows), digests(b_rows)
    if da == db and len(da) == 1:
        return ""
    return (f"Note: a ran on simulator {', '.join(sorted(da))}, b on {', '.join(sorted(db))} (digests of "
            "what the simulator renders and does): the difference may be of the simulator as well as of the method.")


def logged_methods(out_dir) -> list[str]:
    """Every row a results folder holds, in the table's order: a run of one row rewrites the
    folder's table with the others still in it."""
    return [m for m in METHODS if (Path(out_dir) / f"{m}.jsonl").exists()]


def table(out_dir, methods):
    """Table I from the per-episode logs: Markdown and CSV in out_dir."""
    lines = ["| method | episodes | blocked % | SR@10 | SR@30 | SR@50 | SR@inf | SPL@10 | SPL@30 | SPL@50 | SPL@inf | "
             "collisions | path m | pose error m | latency ms | wall s/episode | loop |", "|" + "---|" * 17]
    csv = ["method,label,episodes,blocked_share,SR@10,SR@30,SR@50,SR@inf,SPL@10,SPL@30,SPL@50,SPL@inf,collisions,"
           "path_length,pose_error_m,latency_ms,wall_s_per_episode,protocol"]
    summaries = {}
    worker_s = 0.0
    versions = set()
    for m in methods:
        rows = load_rows(Path(out_dir) / f"{m}.jsonl")
        if not rows:
            continue
        worker_s += sum(r.get("wall_s", 0.0) for r in rows)
        s = summarise([episode_result(r) for r in rows])
        s["wall_s"] = float(np.mean([r.get("wall_s", float("nan")) for r in rows]))
        s["pose_error"] = float(np.mean([r.get("pose_error", float("nan")) for r in rows]))   # older logs have none
        s["protocol"] = max(protocol_of(r) for r in rows)   # one per log (the runner never mixes them)
        versions.add(s["protocol"])
        summaries[m] = s
        label = METHODS[m].label if m in METHODS else m
        lines.append(f"| {label} | {s['episodes']} | {100 * s['blocked_share']:.0f} | {s['SR@10']:.1f} | "
                     f"{s['SR@30']:.1f} | {s['SR@50']:.1f} | {s['SR@inf']:.1f} | {s['SPL@10']:.1f} | "
                     f"{s['SPL@30']:.1f} | {s['SPL@50']:.1f} | {s['SPL@inf']:.1f} | {s['collisions']:.1f} | "
                     f"{s['path_length']:.1f} | {_cell(s['pose_error'], 2)} | {_cell(s['latency_ms'])} | "
                     f"{_cell(s['wall_s'])} | v{s['protocol']} |")
        csv.append(",".join(str(round(v, 4)) if isinstance(v, float) else str(v) for v in
                            [m, f'"{label}"', s["episodes"], s["blocked_share"], s["SR@10"], s["SR@30"], s["SR@50"],
                             s["SR@inf"], s["SPL@10"], s["SPL@30"], s["SPL@50"], s["SPL@inf"], s["collisions"],
                             s["path_length"], s["pose_error"], s["latency_ms"], s["wall_s"], s["protocol"]]))
    lines += ["", runtime_line(worker_s)]
    lines += [f"Loop v{v}{' (the current one)' if v == PROTOCOL else ''}: {PROTOCOLS[v]}." for v in sorted(versions)]
    (Path(out_dir) / "table.md").write_text("\n".join(lines) + "\n")
    (Path(out_dir) / "table.csv").write_text("\n".join(csv) + "\n")
    return "\n".join(lines), summaries


def runtime_line(worker_s, workers=2):
    """What the table's episodes cost, from their logged wall times: the benchmark's runtime on
    `workers` cores is this over the workers (world building and model loading not counted)."""
    return (f"Episode time in these logs: {worker_s:.0f} s = {worker_s / 3600:.2f} h on one core, "
            f"{worker_s / 3600 / workers:.2f} h on {workers} workers.")


def _cell(v, digits=1):
    """A figure for the table; '-' where a method has none (no policy, the ground-truth pose, or
    logs from before the figure was logged)."""
    return "-" if not math.isfinite(v) or v == 0 else f"{v:.{digits}f}"



def agreement(out_dir, other_dir, method) -> str:
    """The same row in two folders (the graph's and the fast evaluator's logs of the same
    episodes) -> Markdown: SR@inf of each on the episodes both hold, the share of episodes
    whose outcome (reached or not, tau_c = inf) agrees, and each episode where it does not."""
    a = {(r["scene"], r["episode"]): r for r in load_rows(Path(out_dir) / f"{method}.jsonl")}
    b = {(r["scene"], r["episode"]): r for r in load_rows(Path(other_dir) / f"{method}.jsonl")}
    keys = sorted(set(a) & set(b))
    if not keys:
        raise SystemExit(f"eval: --agreement: {out_dir} and {other_dir} share no episode of {method}")
    sr_a = 100.0 * np.mean([a[k]["success"] for k in keys])
    sr_b = 100.0 * np.mean([b[k]["success"] for k in keys])
    same = [k for k in keys if a[k]["success"] == b[k]["success"]]
    loop_a, loop_b = (next(iter(rows.values())).get("loop", "fast") for rows in (a, b))
    lines = [f"{method}: {loop_a} ({out_dir}) against {loop_b} ({other_dir}) on {len(keys)} shared episodes", "",
             f"SR@inf {sr_a:.1f} ({loop_a}) vs {sr_b:.1f} ({loop_b}): {sr_a - sr_b:+.1f} points; outcome agrees in "
             f"{len(same)} of {len(keys)} ({100.0 * len(same) / len(keys):.0f}%)", "",
             f"| scene | episode | {loop_a} | {loop_b} | {loop_a} collisions | {loop_b} collisions | "
             f"{loop_a} latency ms | {loop_a} final m |", "|" + "---|" * 8]
    for k in keys:
        if k not in same:
            ra, rb = a[k], b[k]
            lines.append(f"| {k[0]} | {k[1]} | {'reached' if ra['success'] else ra.get('outcome', 'not reached')} | "
                         f"{'reached' if rb['success'] else 'not reached'} | {ra['collisions']} | {rb['collisions']} | "
                         f"{ra.get('latency_ms', 0):.0f} | {ra['final_distance']:.2f} |")
    text = "\n".join(lines) + "\n"
    (Path(out_dir) / f"agreement_{method}.md").write_text(text)
    return text
