"""The paper's claims and this project's regression values, checked on the real pipeline run
(150 frames, 140 training, 10 modes: the paper's settings, from config.yaml).

The reconstructions use the configured LLSE noise variance (``model.noise_var: auto``, the
probabilistic-PCA residual of the kept modes); metrics.json also records the noise-free ones.
"""

import json
from pathlib import Path

import numpy as np
import pytest
from helpers import planned_rules

from lipphys.core.io import load_json, save_json
from lipphys.paper.values import paper_results

REFERENCE = Path(__file__).parent / "reference" / "metrics.json"
REL_TOL = 1e-6  # the run is deterministic on this machine; any real change must be deliberate


@pytest.fixture(scope="module")
def metrics(pipeline):
    return load_json(pipeline / "results/metrics/metrics.json")


def test_metrics_files_have_design_keys(pipeline, metrics):
    assert set(metrics["table1"]) == {"xyz8", "yz", "xy"}
    for case in metrics["table1"].values():
        assert set(case) == {"modes", "full"}
    assert set(metrics["table1_vs_truth"]) == {"xyz8", "yz", "xy"}
    csv = (pipeline / "results/metrics/table1.csv").read_text().splitlines()
    assert len(csv) == 4 and csv[0].startswith("case,")
    assert metrics["paper"] == paper_results()


def test_ten_modes_explain_at_least_98_percent(metrics):
    assert metrics["variance_explained"] >= 0.98, metrics["variance_explained"]


def test_profile_beats_frontal(metrics):
    t = metrics["table1"]
    assert t["yz"]["modes"] < t["xy"]["modes"], t


def test_eight_points_beat_frontal(metrics):
    t = metrics["table1"]
    assert t["xyz8"]["modes"] < t["xy"]["modes"], t


def test_profile_beats_eight_points(metrics):
    t = metrics["table1"]
    assert t["yz"]["modes"] < t["xyz8"]["modes"], t


def test_modes_and_full_covariance_within_factor_3(metrics):
    for case, v in metrics["table1"].items():
        ratio = v["modes"] / v["full"]
        assert 1 / 3 <= ratio <= 3, (case, ratio)


def test_every_entry_within_factor_10_of_paper(metrics):
    paper = paper_results()["table1"]
    for case, v in metrics["table1"].items():
        for kind in ("modes", "full"):
            ratio = v[kind] / paper[case][kind]
            assert 0.1 <= ratio <= 10, (case, kind, ratio)


def _flatten(d, prefix=""):
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flatten(v, f"{prefix}{k}."))
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            out[prefix + k] = float(v)
    return out


def test_regression_against_reference(metrics):
    """metrics.json must match tests/reference/metrics.json (regenerate it on purpose with
    ``python tests/update_reference.py`` after a change that moves the numbers)."""
    ref = _flatten(json.loads(REFERENCE.read_text()))
    got = _flatten({k: metrics[k] for k in ("variance_explained", "noise_var", "table1",
                                            "table1_vs_truth", "table1_noise_free")})
    assert set(ref) == set(got)
    for k in ref:
        assert got[k] == pytest.approx(ref[k], rel=REL_TOL), k


BEYOND = ("beyond_split", "beyond", "beyond_figures")


@pytest.mark.parametrize("override, expected", [
    (None, set()),
    # learn, evaluate and what depends on them (section 6.1, the figures, the 3D views and the
    # book) -- nothing upstream.
    ("model={n_modes: 8}", {"learn", "evaluate", "figures", "views3d", "book", *BEYOND}),
    # the split is made by learn: no FEM (rest_state, deform) reruns.
    ("model={n_train: 130}", {"learn", "evaluate", "figures", "views3d", "book", *BEYOND}),
    # a section-6.1 setting reruns section 6.1 and the book only.
    ("beyond={n_samples: 50}", {"beyond", "beyond_figures", "book"}),
])
def test_dag_is_complete_and_a_change_reruns_only_its_dependants(pipeline, override, expected):
    assert planned_rules(pipeline, override) == expected


def non_finite_paths(obj, prefix=""):
    """Key paths of every null (a NaN or inf written by ``save_json``) or non-finite number."""
    if isinstance(obj, dict):
        return [p for k, v in obj.items() for p in non_finite_paths(v, f"{prefix}{k}.")]
    if isinstance(obj, list):
        return [p for i, v in enumerate(obj) for p in non_finite_paths(v, f"{prefix}{i}.")]
    if obj is None or (isinstance(obj, float) and not np.isfinite(obj)):
        return [prefix.rstrip(".")]
    return []


def test_non_finite_check_sees_what_save_json_hides(tmp_path):
    # save_json writes NaN as null: the check must see the null (the old test dropped it).
    save_json(tmp_path / "m.json", {"table1": {"xy": {"modes": float("nan"), "full": 1.0}},
                                    "eigenvalues": [1.0, float("inf")]})
    found = non_finite_paths(load_json(tmp_path / "m.json"))
    assert sorted(found) == ["eigenvalues.1", "table1.xy.modes"]


def test_metrics_are_finite(metrics):
    """No stage may hand a silent NaN to the results."""
    assert non_finite_paths(metrics) == []
