"""The balance-force controller's pure-numpy side (paper §III–IV and Appendix).

`model` (the reduced model, §III), `equilibrium` (§IV.A), `linearization` (eqs. 14
and 19), `design` (eqs. 15–22), `errors` (its design failures), `constrained` (the
constraint QP around the LQR that §VI suggests), `mpc` (the same over a horizon),
`friction_split` (the friction-optimal split), `internal_forces` (the internal part of the
contact wrenches and its distribution), and the moving references of §VI in `motion`:
`motion.path` (CoM keyframes), `motion.reference` (x*(t), u*(t) and the wrenches along a
path), `motion.tvlqr` (K(t): a time-varying LQR, whose `method="drake"` uses Drake's
`FiniteHorizonLinearQuadraticRegulator`, the one pydrake import here, or gains scheduled
over the path's equilibria) and `motion.table` (their samples for the loop). No Drake
systems.
"""
