"""The workflow on a cluster, tested without one.

A short experiment (fewer frames, a 2-seed study) runs twice: locally, and through
Snakemake's ``cluster-generic`` executor with ``tests/cluster_submit.py`` as the submit
command -- each job in a separate process with a bare environment and working directory of
its own. Both must finish, every job must have asked for threads, memory and time, and the
two runs' results must be byte-identical. The SLURM profile must plan the whole DAG with
every rule's resources set.
"""

import filecmp
import json
import re
import sys

import pytest
import yaml
from helpers import REPO, snakemake

from lipphys.core.resources import MEASURED, rule_resources

pytestmark = pytest.mark.dag
#: The study alone: its points are 2 whole chains (seed 1's and the sweep's are the configured
#: run's chain).
TARGETS = ["results/study/sweep.csv"]


def short_config():
    """The repository's config.yaml, made short: 40 frames, a short utterance, 2 seeds."""
    with open(REPO / "config.yaml") as fh:
        cfg = yaml.safe_load(fh)
    cfg["speaker"].update(n_frames=40, utterance=["rest", "a", "o", "i", "u", "f", "e", "rest"],
                          token_ms=170)
    cfg["model"].update(n_train=32)
    # The book's figure of the surface subject (rule ``subject``) paints it for the run's
    # seed: on this short take seed 1's painter could only put four marks nearer other
    # marks' sites (``subject.PaintRules.nearer_another_site``) and refuses; seed 2's can.
    # The study's two seeds are still 1 and 2.
    cfg["seed"] = 2
    cfg["calibration"].update(n_poses=15, min_images=15)
    # Each sweep's one value is the configured one: that point is the configured run itself
    # (no third chain), and the results chapter still shows the sweep's table.
    cfg["study"] = {"seeds": [1, 2],
                    "sweep": {"speaker.protrusion_mm": [cfg["speaker"]["protrusion_mm"]],
                              "speaker.subject": [cfg["speaker"]["subject"]]}}
    # Section 6.1's splits, from the phonemes this utterance has.
    cfg["beyond"].update(splits={"labiodental": ["f"], "rounded": ["u", "o"]},
                         train_sizes=[10, 20, 30])
    return cfg


def _workdir(path):
    path.mkdir()
    (path / "config.yaml").write_text(yaml.safe_dump(short_config(), sort_keys=False))
    return path


def _results(work):
    skip = {"logs", "benchmarks"}
    return sorted(p.relative_to(work) for p in (work / "results").rglob("*")
                  if p.is_file() and not skip & set(p.relative_to(work).parts))


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("cluster")
    local = _workdir(base / "local")
    snakemake(local, *TARGETS, "--cores", "2")
    remote = _workdir(base / "remote")
    ledger = base / "ledger.jsonl"
    submit = (f"{sys.executable} {REPO / 'tests' / 'cluster_submit.py'} {ledger} "
              "{threads} {resources.mem_mb} {resources.runtime} {rule}")
    snakemake(remote, *TARGETS, "--cores", "2", "--executor", "cluster-generic",
              "--cluster-generic-submit-cmd", submit, "--jobs", "8", "--latency-wait", "5")
    jobs = [json.loads(line) for line in ledger.read_text().splitlines()]
    return local, remote, jobs


def test_every_job_ran_apart_and_asked_for_its_resources(runs):
    local, _, jobs = runs
    rules = {j["rule"] for j in jobs}
    assert {"mesh", "speaker", "render", "calibrate", "track", "triangulate", "normalize",
            "diagnostics", "rest_state", "deform", "learn", "evaluate", "study"} <= rules
    assert all(j["returncode"] == 0 for j in jobs), [j for j in jobs if j["returncode"]]
    cfg = short_config()
    for j in jobs:
        want = rule_resources(j["rule"], cfg)
        assert (j["threads"], j["mem_mb"], j["runtime"]) == \
            (want["threads"], want["mem_mb"], want["runtime"]), j
    # 2 runs of the chain (the 2 seeds), one study table.
    assert sum(j["rule"] == "render" for j in jobs) == 2
    assert sum(j["rule"] == "study" for j in jobs) == 1


def test_the_cluster_run_is_byte_identical_to_the_local_run(runs):
    local, remote, _ = runs
    files = _results(local)
    assert files == _results(remote)
    assert len(files) > 50
    different = [str(f) for f in files if not filecmp.cmp(local / f, remote / f,
                                                         shallow=False)]
    assert not different, different


def test_resources_scale_with_the_footage():
    cfg = short_config()
    small = rule_resources("render", cfg)
    cfg["speaker"]["n_frames"] *= 4
    big = rule_resources("render", cfg)
    assert big["mem_mb"] > small["mem_mb"] and big["runtime"] >= small["runtime"]
    assert rule_resources("mesh", cfg) == rule_resources("mesh", short_config())
    with pytest.raises(ValueError, match="no resources for rule"):
        rule_resources("nonesuch", cfg)


def test_the_workers_rules_take_two_threads_only_for_a_run_alone():
    """A run with no study: the tracking and the calibration images are its critical path and
    get two threads; beside a study's points they get one (they pack better)."""
    from lipphys.core.resources import ALONE_THREADS

    cfg = short_config()
    for rule in ALONE_THREADS:
        assert rule_resources(rule, cfg)["threads"] == MEASURED[rule][2] == 1
        assert rule_resources(rule, cfg, alone=True)["threads"] == 2
    assert rule_resources("render", cfg, alone=True) == rule_resources("render", cfg)


def test_the_slurm_profile_plans_the_whole_dag_with_every_rules_resources(tmp_path):
    work = _workdir(tmp_path / "slurm")
    res = snakemake(work, "-n", "--profile", REPO / "workflow" / "profiles" / "slurm",
                    "--config", "study={seeds: [1, 2]}")
    out = res.stdout + res.stderr
    jobs = re.findall(r"^rule (\w+):\n(.*?)(?=^\S|\Z)", out, flags=re.M | re.S)
    planned = {name for name, _ in jobs}
    assert planned >= set(MEASURED)
    for name, body in jobs:
        if name == "all":
            continue
        resources = re.search(r"resources: (.*)", body).group(1)
        for key in ("mem_mb=", "runtime=", "slurm_partition=", "slurm_account="):
            assert key in resources, (name, resources)
        assert re.search(r"threads: \d+", body) or "threads" not in body, (name, body)


def test_claims_json_is_complete_and_agrees_with_the_table(runs):
    import csv

    from lipphys.evaluate.claims import CLAIMS

    local, _, _ = runs
    claims = json.loads((local / "results/study/claims.json").read_text())
    with open(local / "results/study/table1_by_seed.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert claims["seeds"] == [r["value"] for r in rows] == ["1", "2"]
    assert set(claims["claims"]) == {c[0] for c in CLAIMS}
    for cid, statement, quantity, *_ in CLAIMS:
        c = claims["claims"][cid]
        assert c["verdict"] in ("holds", "fails", "undecided") and c["statement"] == statement
        for r in rows:
            from_table = quantity({k: (float(v) if k != "point" and k != "key" and
                                       k != "value" else v) for k, v in r.items()})
            assert c["per_seed"][r["value"]] == pytest.approx(from_table, rel=2e-5), cid


def test_the_results_chapter_states_the_claims_across_the_study_s_seeds(runs):
    """With a seed study configured, the book's results chapter shows each claim across the
    seeds, with the verdict and interval of ``claims.json``."""
    import html as htmlmod
    import re

    local, _, _ = runs
    snakemake(local, "results/book/html/index.html", "--cores", "2")
    claims = json.loads((local / "results/study/claims.json").read_text())
    page = htmlmod.unescape((local / "results/book/html/results.html").read_text())
    table = re.search(r"<table class='table' id='claims-seeds'>.*?</table>", page, re.S)
    assert table, "the claims across seeds are not in the results chapter"
    for c in claims["claims"].values():
        row = re.search(rf"<tr><td>{re.escape(c['statement'])}</td>(.*?)</tr>", table.group(0),
                        re.S)
        assert row and f"<td>{c['verdict']}</td>" in row.group(1), c["statement"]
    # the protrusion sweep's table: one row per swept value, the ratios of its Table 1
    import csv

    with open(local / "results/study/sweep.csv") as fh:
        swept = [r for r in csv.DictReader(fh) if r["key"] == "speaker.protrusion_mm"]
    sweep = re.search(r"<table class='table' id='protrusion-sweep'>.*?</table>", page, re.S)
    assert sweep and len(swept) == 1, "the protrusion sweep is not in the results chapter"
    cells = re.findall(r"<td>([0-9.]+)</td>", sweep.group(0))
    r = swept[0]
    assert float(cells[0]) == float(r["value"])
    assert float(cells[1]) == pytest.approx(float(r["xy_modes"]) / float(r["yz_modes"]),
                                            abs=0.006)
    # the two worlds' table (one world here, the configured one): Table 1 against the truth
    # both ways and the chain's figures, as sweep.csv has them
    with open(local / "results/study/sweep.csv") as fh:
        world = [r for r in csv.DictReader(fh) if r["key"] == "speaker.subject"]
    table = re.search(r"<table class='table' id='worlds'>.*?</table>", page, re.S)
    assert table and len(world) == 1, "the two worlds' table is not in the results chapter"
    w = world[0]
    row = re.search(rf"<tr><td>{w['value']}</td>(.*?)</tr>", table.group(0), re.S)
    cells = re.findall(r"<td>([^<]*)</td>", row.group(1))
    assert [float(c) for c in cells[:3]] == pytest.approx(
        [float(w[f"truth_{c}_modes"]) for c in ("xyz8", "yz", "xy")], rel=6e-3)
    assert [float(c) for c in cells[3:7]] == pytest.approx(
        [float(w[f"surface_{c}_modes"]) for c in ("xyz8", "yz", "xy")]
        + [float(w["deformation_surface_mm"])], abs=0.006)
    assert cells[8] == f"{w['unflagged_over_2px_direct']} / {w['unflagged_over_2px_mirror']}"
    # the tracking error split at the ink the views show
    for cell, kind in ((cells[9], "ink_offset_rms"), (cells[10], "tracking_vs_ink_rms")):
        assert [float(c) for c in cell.split(" / ")] == pytest.approx(
            [float(w[f"{kind}_{v}_px"]) for v in ("direct", "mirror")], abs=0.006)
