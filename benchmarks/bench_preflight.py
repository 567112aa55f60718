"""Benchmark of the synthetic world's preflight: ``filmed_performance`` (the speaker
simulated, the ink marks painted, every mark's visibility checked), which the config preflight
runs at DAG parse time and the ``speaker`` rule again, for each kind of subject on seeds 1-10.

The surface subject's painter dominates its time (``lipphys.synth.subject.mark_params`` and
the rehearsal's ray tests in ``lipphys.synth.speaker.SurfaceSubject.paint``). Writes
``results/bench/preflight.json`` and prints a Markdown table for ``benchmarks/README.md``.
A refused seed is timed too (the preflight's work up to the refusal).

    python benchmarks/bench_preflight.py
"""

from __future__ import annotations

import copy
import json
import time
from pathlib import Path

import numpy as np
import yaml

from lipphys.model import mesh
from lipphys.synth.occlusion import filmed_performance

SEEDS = range(1, 11)


def main(out="results/bench/preflight.json"):
    base = yaml.safe_load(open("config.yaml"))
    m = mesh.build_mesh()
    result = {}
    for subject in ("model", "surface"):
        cfg = copy.deepcopy(base)
        cfg["speaker"]["subject"] = subject
        rows = []
        for seed in SEEDS:
            t0 = time.perf_counter()
            try:
                filmed_performance(m.nodes, m.markers, cfg["speaker"], cfg["rig"], seed)
                refused = None
            except ValueError as err:
                refused = str(err)
            rows.append({"seed": seed, "s": round(time.perf_counter() - t0, 2),
                         "refused": refused})
        seconds = [r["s"] for r in rows]
        result[subject] = {"runs": rows, "median_s": float(np.median(seconds)),
                           "max_s": float(max(seconds)),
                           "refused": sum(r["refused"] is not None for r in rows)}
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    Path(out).write_text(json.dumps(result, indent=2) + "\n")
    print("| subject | median s | max s | refused of 10 |\n|---|---|---|---|")
    for subject, r in result.items():
        print(f"| {subject} | {r['median_s']:.2f} | {r['max_s']:.2f} | {r['refused']} |")


if __name__ == "__main__":
    main()
