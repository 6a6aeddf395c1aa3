"""Moving references for the BFC (paper §VI), pure numpy and scipy.

`path` (CoM keyframes and their time laws), `reference` (x*(t), u*(t) and the contact
wrenches along a path, its feasibility check), `tvlqr` (K(t): the time-varying LQR or gains
scheduled over static designs, and a loop on the reduced model) and `table` (the reference
tabulated for a 1 kHz loop).
"""
