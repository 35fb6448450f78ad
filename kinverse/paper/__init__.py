"""The paper's practical example (Section 3): DEXTER, with and without gain adjusting.

Reproduces the two sets of simulations of Figs. 3.2 and 3.3 on the built-in
DEXTER-like arm, whose dimensions are **assumed** (the paper publishes none; see
``kinverse.robots.info("dexter")`` and ``docs/paper.md``):

- **Set 1**: the rail q1 blocked, the arm q2-q4 non-redundant for a 3-D position task; a
  straight line parallel to the floor passing ``distance`` (15 cm) from the q2 axis, on
  which the shoulder singularity lies (||j_2|| is the distance of the tool from it).
- **Set 2**: q1 released (4 joints for 3 task rows); a horizontal line crossing the
  plane of the q1 and q2 axes, with a component along the rail.

Each set runs the Jacobian-transpose scheme of Fig. 2.1 without (curve 1) and with
(curve 2) the gain adjustment k_i / max(||j_i(q)||, eps) of Eq. (2.3), in discrete time.

**The fair comparison.** Both schemes share the sampling time, trajectory, initial
configuration and the base gain k. Plain: K = k I. Adjusted: k_i = k max(||j_i(q0)||, eps),
so that at the start both schemes apply exactly the same joint gains (the robust gains
normalized at the initial configuration); any difference later comes from the adjustment
alone. Beyond the paper: a sweep of the line's distance from the singular axis and of the
gain level, and both sets run with the pseudo-inverse (Eq. 1.3) and damped least squares
(Nakamura and Hanafusa) for context.

The package holds the experiments as data and runs: :mod:`~kinverse.paper.settings` (the
parameters and the assumed geometry), :mod:`~kinverse.paper.runs` (the simulations and their
measures), :mod:`~kinverse.paper.report` (table, summary, text, files). The figures are
:mod:`kinverse.plotting.paper`; the command line is :mod:`kinverse.cli.paper`.

Python: ``report = kinverse.paper.run()`` then ``kinverse.paper.write_outputs(report, folder)``;
command line: ``kinverse paper [--out FOLDER] [--json] ...``.
"""

from kinverse.paper.report import describe, output_names, summary, write_outputs
from kinverse.paper.runs import Report, Run, SweepPoint, run
from kinverse.paper.settings import Settings, arm_configuration

__all__ = ["Report", "Run", "Settings", "SweepPoint", "arm_configuration", "describe", "output_names", "run",
           "summary", "write_outputs"]
