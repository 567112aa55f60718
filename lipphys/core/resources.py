"""What each rule asks a scheduler for (threads, memory, wall time), from measured runs.

The base figures are the ``benchmark:`` files of a run of the configured experiment on the
project machine (2 cores; ``results/benchmarks/*.tsv``: wall seconds ``s`` and peak resident
memory ``max_rss``), with headroom: memory x2 and at least 500 MB, wall time x5 and at least
2 minutes (cluster nodes are slower, and a queue's minimum is usually a minute or more). The
rules whose work grows with the footage -- render, track, figures -- scale with frames x
pixels.
"""

from __future__ import annotations

import math

#: Measured on the configured run (150 frames, 1280 x 720): (wall s, peak RSS MB, threads).
MEASURED = {
    "mesh": (0.65, 111, 1), "speaker": (0.63, 58, 1), "render": (31.9, 1162, 2),
    "calibration_images": (5.0, 485, 1),
    "calibrate": (6.3, 159, 1), "track": (5.2, 350, 1), "triangulate": (0.23, 80, 1),
    "normalize": (0.57, 83, 1), "diagnostics": (0.63, 82, 1), "rest_state": (0.38, 80, 1),
    "ink_centres": (5.7, 460, 1),
    "deform": (0.40, 80, 1), "learn": (0.16, 80, 1), "evaluate": (0.57, 88, 1),
    "beyond_split": (2.5, 200, 1), "beyond": (6.0, 250, 1), "beyond_figures": (3.0, 250, 1),
    "views3d": (3.0, 300, 1), "subject": (7.7, 400, 1),
    "figures": (5.1, 443, 1), "book": (11.1, 252, 1), "study": (1.0, 150, 1),
}
#: Rules that share their work out among worker processes, and how many they use when the
#: configured run is the only run (no study points): then the render holds both cores and
#: these jobs are the chain's critical path. Beside a study's other points a one-thread job
#: packs better (its serial part would hold the second core idle).
ALONE_THREADS = {"track": 2, "calibration_images": 2}
#: The footage the measurements were made on: frames x pixels.
MEASURED_FOOTAGE = 150 * 1280 * 720
#: Rules whose time and memory grow with the footage's size.
FOOTAGE_RULES = ("render", "track", "figures")
MEMORY_HEADROOM, MIN_MEMORY_MB = 2.0, 500
TIME_HEADROOM, MIN_RUNTIME_MIN = 5.0, 2


def footage_scale(cfg):
    """The footage's size relative to the measured one (frames x pixels)."""
    width, height = cfg["rig"]["image_size"]
    return cfg["speaker"]["n_frames"] * width * height / MEASURED_FOOTAGE


def rule_resources(rule, cfg, alone=False):
    """Threads and the resources of one rule for a config.

    Parameters
    ----------
    rule : str
        A rule of the DAG (``MEASURED``).
    cfg : dict
        The run's config.
    alone : bool
        The configured run is the only run (the study has no points): ``ALONE_THREADS``.

    Returns
    -------
    dict
        ``threads``, ``mem_mb``, ``runtime`` (minutes), all int.
    """
    if rule not in MEASURED:
        raise ValueError(f"no resources for rule {rule!r}: add its measurement to MEASURED")
    seconds, mem_mb, threads = MEASURED[rule]
    if alone:
        threads = ALONE_THREADS.get(rule, threads)
    scale = footage_scale(cfg) if rule in FOOTAGE_RULES else 1.0
    return {
        "threads": threads,
        "mem_mb": int(max(MIN_MEMORY_MB, math.ceil(MEMORY_HEADROOM * mem_mb * scale))),
        "runtime": int(max(MIN_RUNTIME_MIN, math.ceil(TIME_HEADROOM * seconds * scale / 60))),
    }
