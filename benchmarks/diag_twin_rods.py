"""The twin iteration on rods and casts it was not set up on (issue 11): prints JSON.

Not a timing benchmark. For each case the lab's rod is the Table 1 rod with
every stiffness scaled so its first mode is off by E (or the Table 1 rod with
a section 6.1 cast), while the twin still starts from the *Table 1* model
with the studies' model error (``studies.twin.model_error_pct``). The robust
iteration (``shaping.design: robust``, ``studies.robust_iteration: twin``, the
config's other defaults) runs to n = 5 on that rod; reported are the
reduction at every kept n against that rod's nominal cast, and the n = 3 (or
last kept) trajectory played unchanged on rods whose first mode is off by
-10 / +10 % from *that* rod.

Run ``python benchmarks/diag_twin_rods.py [CASE ...]`` with CASE a first-mode
error in % (``-20``) or a cast name (``forward``); default: -20 -10 10 20
forward back (about 30 s each on one core).
"""

from __future__ import annotations

import dataclasses
import json
import sys
import warnings

from flycast_analysis.config import load_config
from flycast_analysis.errors import DataQualityWarning
from flycast_analysis.sim import simulate_cast
from flycast_analysis.studies import stiffness_scale_for, study_settings
from flycast_analysis.studies._robustness import tip_p2p

CASES = ("-20", "-10", "10", "20", "forward", "back")


def _scaled(rod, error: float, handle: float):
    return dataclasses.replace(
        rod, stiffness=rod.stiffness * stiffness_scale_for(rod, error, handle)
    )


def run(case: str) -> dict:
    cfg = load_config(None)
    kw = {"sysid_method": "free", "x0_source": "measured", "design": "robust"}
    if case.lstrip("+-").replace(".", "").isdigit():
        st = study_settings(cfg, **kw)
        h = float(
            simulate_cast(st.rod, st.arm, st.cast, duration_s=st.cast.t_end_s + 1).theta[-1, 0]
        )
        st = dataclasses.replace(st, rod=_scaled(st.rod, float(case) / 100.0, h))
    else:
        st = study_settings(cfg, cast=case, **kw)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataQualityWarning)
        res = st.run(5, on_failure="stop")
    recs = res.records
    p0 = recs[0].measurement.p2p_stop.value_m
    h = float(recs[0].sim.theta[-1, 0])
    k = min(3, len(recs) - 1)
    off = {}
    for e in (-0.1, 0.1):
        rod = _scaled(st.rod, e, h)
        shaped = tip_p2p(rod, st.arm, recs[k].trajectory, window_s=st.window_s)[0]
        off[f"{100 * e:+g}"] = round(
            1 - shaped / tip_p2p(rod, st.arm, st.cast, window_s=st.window_s)[0], 4
        )
    return {
        "case": case,
        "reduction_by_n": [round(1 - r.measurement.p2p_stop.value_m / p0, 4) for r in recs],
        "n_used": recs[k].n,
        "n3_trajectory_on_rods_off_by_pct": off,
        "stopped": res.stopped,
        "trials": res.details["trials"] if res.details else None,
        "peak_correction_deg": [
            round(i["peak_correction_deg"], 1) for i in res.details["iterations"]
        ]
        if res.details
        else None,
    }


if __name__ == "__main__":
    print(json.dumps([run(c) for c in (sys.argv[1:] or CASES)], indent=1))
