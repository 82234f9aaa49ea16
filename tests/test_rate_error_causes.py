"""The Figs 9-10 causes study (benchmark.studies.rate_error_causes).

The readings are checked against their definitions with code that does not share the study's
path: the inertial reading of w0 with scipy's rotations, the criteria on hand-made peak rows,
and the verdict on a reduced grid of case 3 whose outcome is read off the physics (with both
target rotation vectors principal, the cubic breaks where the remaining angle passes 180 deg,
so the rate error jumps there and the rate direction flips).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from benchmark.studies.rate_error_causes import (CLAIM_TIME, DIRECTIONS, cause_case, causes_verdict,
                                         picture_criteria, rate_error_causes)


def test_inertial_w0_reading_is_the_body_rate_whose_inertial_components_are_w0(paper_cases):
    case = paper_cases["paper-3"]
    read = cause_case(case, 1.0, "inertial")
    # q is inertial to body, [x, y, z, w]: scipy's rotation of q maps body to inertial
    np.testing.assert_allclose(Rotation.from_quat(np.array(case.q0)).apply(np.array(read.w0)), case.w0,
                               rtol=0, atol=1e-15)
    same = cause_case(case, 2.0, "body")
    assert np.array_equal(same.w0, case.w0) and same.sample_period == 2.0
    with pytest.raises(ValueError, match="w0_frame must be one of"):
        cause_case(case, 1.0, "orbit")


def _row(startup, late, late_time, other, turn_time, share):
    turns = {label: {"nearest_time": turn_time, "nearest_share": share, "fastest_time": 0.0,
                     "fastest_deg_s": 1.0} for label, _, _ in DIRECTIONS}
    return {"startup_peak_deg_s": startup, "late_peak_deg_s": late, "late_time": late_time,
            "other_peak_deg_s": other, "turns": turns}


def test_the_four_parts_of_the_picture_on_hand_made_rows():
    picture = _row(0.1, 0.05, CLAIM_TIME + 3, 0.01, CLAIM_TIME + 4, 1.0)
    assert picture_criteria(picture) == dict(startup_spike=True, one_late_spike=True,
                                             about_120_s=True, at_body_turn=True)
    humps = _row(0.045, 0.013, 93.0, 0.0066, 108.0, 1.0)  # the default reading's shape
    assert picture_criteria(humps) == dict(startup_spike=True, one_late_spike=False,
                                           about_120_s=False, at_body_turn=False)
    slow_turn = _row(0.1, 0.05, CLAIM_TIME, 0.01, CLAIM_TIME, 0.2)  # a turn, not a fast one
    assert not picture_criteria(slow_turn)["at_body_turn"]
    far = _row(0.1, 0.05, CLAIM_TIME + 11, 0.01, CLAIM_TIME + 11, 1.0)
    assert not picture_criteria(far)["about_120_s"]


def test_only_the_all_principal_inertial_reading_gives_the_picture_on_case_3(paper_cases):
    study = rate_error_causes({"paper-3": paper_cases["paper-3"]}, dt_values=(1.0,),
                              branches=("continuous", "principal-all"),
                              w0_frames=("body", "inertial"))
    rows = {(r["branch"], r["w0_frame"]): r for r in study["rows"]}
    assert all(r["status"] == "ok" for r in rows.values())
    spike = rows[("principal-all", "inertial")]
    assert spike["score"] == 4
    # the break is where the remaining angle passes 180 deg: the rate direction flips there
    body = spike["turns"][DIRECTIONS[0][0]]
    assert abs(body["fastest_time"] - spike["late_time"]) <= 2.0
    assert spike["late_peak_deg_s"] > 10 * spike["startup_peak_deg_s"]
    assert rows[("continuous", "body")]["score"] < 4
    verdict = causes_verdict(study)
    assert verdict["verdict"] == "reproduced under one reading"
    assert verdict["matching"] == {"principal-all branch, dt = 1 s, inertial w0": ["paper-3"]}
    assert verdict["best"] == ("principal-all", 1.0, "inertial")
