"""Blueprint (layout) of the screenshot in docs/viewing.md: a 3D view of the instrument at the
port and the tissue, and the contact and d3 plots. Needs `pip install rerun-sdk==0.36.3`.

    python3 docs/img/tissue_contact_blueprint.py tissue.rbl
    rerun tissue.rrd tissue.rbl
"""

import sys

import rerun.blueprint as rrb

blueprint = rrb.Blueprint(
    rrb.Horizontal(
        rrb.Spatial3DView(
            origin="world",
            name="RCMM at the port and the tissue",
            eye_controls=rrb.EyeControls3D(position=[0.16, -0.06, 0.10], look_target=[0.0, 0.035, 0.0]),
        ),
        rrb.Vertical(
            rrb.TimeSeriesView(origin="plots/contact", contents=["$origin/force", "$origin/depth"], name="contact force [N], depth [m]"),
            rrb.TimeSeriesView(origin="plots", contents=["$origin/q/d3", "$origin/q_d/d3", "$origin/q_hat/d3"], name="d3: q, q_d, q_hat [m]"),
            rrb.TimeSeriesView(origin="plots/deflection", name="deflection [rad, m]"),
        ),
        column_shares=[3, 2],
    ),
    rrb.TimePanel(timeline="sim_time", play_state="following"),
    collapse_panels=True,
)
blueprint.save("flexjoint", sys.argv[1] if len(sys.argv) > 1 else "tissue.rbl")
