"""The statistical model: one Gaussian (fit and conditioning, eqs. 13-19), the Gaussian mixture
fitted by EM (eqs. 2-4) with its conditional prediction, the normal-inverse-Wishart update of the
improved model (eqs. 20-21), the reward and termination rule of the self-taught expansion
(eqs. 22-23), and the improved model itself (one component per area).

``gaussian`` is the core the others build on (one factorisation with a bounded ridge, one
conditioning primitive, one log-density), and ``checks`` the one input validation they share.
Nothing here knows about robots, cameras, simulations or the book: every function takes and
returns arrays, with the sample vector x = [a, o] (joint angles, then pixels; eq. 15).
"""
