"""8-point fundamental matrix with one radial distortion λ shared by both cameras
(Example 1.1; Kukelova–Pajdla): F_[u] for Table 1's u, 16 solutions.

    (u_l, v_l, 1 + λ r_l²) F (u_r, v_r, 1 + λ r_r²)ᵀ = 0.

The template is an elimination of the duplicated coordinates, as in the published solvers
(unknowns f13, f23, λ in the chart f33 = 1; action 1/λ, a redundant solving set of 29 for 16
solutions): 28×39, within autogen's 32×50, beside Martyushev's 19×39.  It finds the truth on
99.8 % of scenes, a thousand times more accurately before refinement than the paper's
construction, but on about 6 % of scenes it loses real solutions with |λ| in the hundreds,
which no camera gives and the real-root statistics count.  So the paper's construction
(Section 5.1: eq. (26), the quotient basis, R = γ_a·B; 194×210) ships beside it as the
complete template, ``Fl_complete.json``: ``solve_batch_complete`` (the real-root experiments)
solves with it the 10 % of scenes whose solutions the 28×39 does not certify complete.
"""

from __future__ import annotations

from tropdeg.solvers.builtin.spec import BuiltinSpec
from tropdeg.solvers.problem import Camera

SPEC = BuiltinSpec(
    name="Fl",
    model="F",
    config={"parameters": ["l"], "u": [0, 0, 1, 0, 0, 1, 1, 1, 2]},
    camera=Camera((0,), (0,), "", False),
    description="8pt F+λ, one shared λ (Example 1.1, Table 1's F_[u], 16 solutions)",
    scenes="two-view",
    build={
        "formulation": {"unknowns": ["x13", "x23", "l"], "chart": "x33"},
        "actions": ["1/l"],
        "max_wrong_parity": 1.0,
    },
    complete={"formulation": "nullspace", "basis": "standard"},
    published={"autogen": "32×50", "martyushev": "19×39"},
)
