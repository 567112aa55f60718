"""Helpers shared by the tests: small synthetic images, a two-camera rig, the DAG's plan."""

from pathlib import Path

import numpy as np

from lipphys.core.geometry import Camera, look_at

REPO = Path(__file__).resolve().parent.parent


def dot_image(centre, size=(120, 160), radius=4.0):
    yy, xx = np.mgrid[0:size[0], 0:size[1]]
    # Anti-aliased disc by supersampling.
    img = np.zeros(size)
    for dy in np.linspace(-0.375, 0.375, 4):
        for dx in np.linspace(-0.375, 0.375, 4):
            img += np.hypot(xx + dx - centre[0], yy + dy - centre[1]) < radius
    return (200.0 - 170.0 * img / 16).astype(np.float32)


def two_cameras():
    """Two cameras looking at the origin from 450 mm and 380 mm, 270 mm apart sideways (a
    rig's horizontal baseline: epipolar lines run nearly along the rows)."""
    K = np.array([[1500.0, 0, 640], [0, 1500.0, 360], [0, 0, 1]])
    R1, t1 = look_at([60, 0, 450], [0, 0, 0])
    R2, t2 = look_at([-200, 20, 380], [0, 0, 0])
    return (Camera(K, R1, t1, (1280, 720)), Camera(K, R2, t2, (1280, 720)))


def cam_dict(c):
    """A camera as ``cameras.json`` holds it."""
    return {"K": c.K, "dist": np.zeros(5), "R": c.R, "t": c.t}


def snakemake(workdir, *args, snakefile=None, check=True):
    """Run Snakemake on ``workdir`` (the repository's Snakefile unless given); the result."""
    import subprocess
    import sys

    exe = Path(sys.executable).with_name("snakemake")
    cmd = [str(exe), "--snakefile", str(snakefile or REPO / "Snakefile"), "--directory",
           str(workdir), "--cores", "1", *map(str, args)]
    res = subprocess.run(cmd, capture_output=True, text=True)
    if check:
        assert res.returncode == 0, (res.stdout[-2000:], res.stderr[-3000:])
    return res


def planned_rules(workdir, override=None, *targets, snakefile=None):
    """The rules Snakemake would run in ``workdir`` (with ``--config override``, for
    ``targets``), read from ``--summary``'s plan column -- never from its progress text."""
    args = ["--summary", *targets] + (["--config", override] if override else [])
    rows = [line.split("\t") for line in snakemake(workdir, *args,
                                                   snakefile=snakefile).stdout.splitlines()]
    header = rows[0]
    assert header[:3] == ["output_file", "date", "rule"] and header[-1] == "plan", header
    return {r[2] for r in rows[1:] if len(r) == len(header) and r[-1] != "no update"}
