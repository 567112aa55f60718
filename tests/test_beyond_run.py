"""``beyond.json`` as the DAG made it: complete, consistent, and judged against the section-6.1
targets (the ones not met are strict xfails: they keep the check and say by how much)."""

import numpy as np
import pytest

from lipphys.core.io import load_json
from lipphys.evaluate.beyond import PRIORS
from lipphys.evaluate.table1 import CASES


@pytest.fixture(scope="module")
def beyond(pipeline):
    return load_json(pipeline / "results/metrics/beyond.json")


def test_every_split_case_and_prior_is_there(beyond, config):
    assert set(beyond["splits"]) == set(config["beyond"]["splits"])
    for r in (beyond["ordinary"], *beyond["splits"].values()):
        for case in CASES:
            for prior in PRIORS:
                s = r["scores"][case][prior]
                for target in ("paper", "truth"):
                    assert np.isfinite(s["mse"][target])
                    lo, m, hi = s["mse_interval"][target][1], s["mse"][target], \
                        s["mse_interval"][target][2]
                    assert lo <= m <= hi
                    assert s["mse"][target] == pytest.approx(np.mean(s["mse_per_frame"][target]))
                    assert set(s["coverage"][target]) == {"50", "95"}
                    assert s["coverage"][target]["50"] <= s["coverage"][target]["95"]
                assert len(s["node_sd"]) == 204 and np.isfinite(s["surface_mm"])


def test_held_out_frames_are_their_class_and_never_trained_on(beyond, config):
    T = config["speaker"]["n_frames"]
    for r in beyond["splits"].values():
        assert r["n_held"] == len(r["held_frames"]) and r["n_train"] + r["n_held"] <= T


def test_incremental_training_equals_batch(beyond):
    for r in beyond["splits"].values():
        assert r["incremental"]["batch_covariance_max_abs_diff"] < 1e-10
    assert beyond["targets"]["incremental_equals_batch"]


def test_the_physical_prior_alone_fails_where_an_axis_is_unobserved(beyond):
    # Section 6.1: "the original model can produce improbable lip displacements".
    for r in (beyond["ordinary"], *beyond["splits"].values()):
        for case in ("yz", "xy"):
            s = r["scores"][case]
            assert s["physical"]["mse"]["paper"] > 10 * s["learned"]["mse"]["paper"]


@pytest.mark.xfail(strict=True, reason="section-6.1 target not met by the configured run: the "
                   "combined prior is not below both baselines on every held-out class and "
                   "case (see beyond.json targets.held_out). Strict: passes = marker must go.")
def test_combined_prior_below_both_baselines_on_held_out_classes(beyond):
    assert beyond["targets"]["held_out_all_below_both"], beyond["targets"]["held_out"]


@pytest.mark.xfail(strict=True, reason="section-6.1 target not met by the configured run: the "
                   "combined prior's 95 % intervals cover less than 90 % on the held-out "
                   "classes (see beyond.json targets.coverage95_combined). Strict.")
def test_combined_prior_95_percent_coverage_between_90_and_98(beyond):
    assert beyond["targets"]["coverage95_in_range"], beyond["targets"]["coverage95_combined"]


@pytest.mark.xfail(strict=True, reason="section-6.1 target not met by the configured run: on "
                   "ordinary frames the combined prior is worse than the learned one in a case "
                   "(its difference's interval above 0, beyond.json ordinary.vs_learned). It "
                   "has flipped with changes to the footage before. Strict.")
def test_combined_prior_no_worse_than_learned_on_ordinary_frames(beyond):
    """On ordinary frames the combined prior is no worse than the learned one in any case
    (the difference's interval not above 0; beyond.json ordinary.vs_learned). This target
    has flipped with changes to the footage before: it is the configured run's, one seed."""
    assert all(beyond["targets"]["ordinary_no_worse_than_learned"].values()), \
        beyond["ordinary"]["vs_learned"]


@pytest.mark.xfail(strict=True, reason="section-6.1 target not met by the configured run: "
                   "trained one frame at a time, the combined prior ends more than 10 % above "
                   "its error trained from the start on a split (beyond.json "
                   "targets.incremental final_over_from_start). It held on the footage "
                   "compressed by FFmpeg's own encoder, before d7c773a. Strict.")
def test_incremental_training_ends_within_10_percent_of_training_from_the_start(beyond):
    assert beyond["targets"]["incremental_within_10_percent"], beyond["targets"]["incremental"]
