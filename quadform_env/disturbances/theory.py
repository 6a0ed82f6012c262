r"""What the theory predicts for the robust world: the steady slot errors the laws leave under a
constant unmodelled force and under a mass mismatch.

**Derivation.** With the inner loop, each follower's *observed* flat chain is
S¹ = p, S² = ṗ (both true) and S³ = g e₃ − (ζ/M) a, S⁴ (the nominal model's acceleration and
jerk). The plant's true acceleration is v̇ = g e₃ − (ζ/M_p) a + F/M_p, so

.. math::

    \dot S^2 = S^3 + d,\qquad d = \Big(1 − \frac{M}{M_p}\Big)(g e_3 − S^3) + \frac{F}{M_p},

an unmodelled acceleration that the observations do not show. Let the leader hover (r_L = 0,
its flat state constant) and the followers settle: S² = S⁴ = 0 and r = 0, so S³ = −d. At
that equilibrium d = (1 − M/M_p)(g e₃ + d) + F/M_p, i.e. d = (M_p/M − 1) g e₃ + F/M. Every
proof-consistent law (feed-forward and joint) and eq. (9) as printed then has
0 = −(L + H̄) (α¹ X + α³ S³) with X the slot errors, and L + H̄ is nonsingular (Lemma 1), so
per follower, independently of the graph,

.. math::

    X_i = −\frac{α^3}{α^1} S^3_i = \frac{α_p^3}{α_p^1}\Big[\Big(\frac{M_{p,i}}{M} − 1\Big) g\,e_3 + \frac{F_i}{M}\Big].

With the paper's gains α³/α¹ = 2.1875/0.0938 = 23.3 s²: a force of 0.1 N on a 1.5 kg follower
leaves 1.55 m, and 1 % of extra mass 2.29 m (down). The law has no integral action; the
``integral`` baseline removes these offsets.
"""

from __future__ import annotations

import numpy as np

from quadform_env.control.gains import FollowerGains
from quadform_env.physics import QuadrotorParams


def steady_slot_error(
    force=(0.0, 0.0, 0.0),
    mass_ratio: float = 1.0,
    gains: FollowerGains = FollowerGains(),
    params: QuadrotorParams = QuadrotorParams(),
) -> np.ndarray:
    """The steady slot error X [m] (3,) (or (..., 3)) of a follower under a constant force F
    [N] (world frame, z down) and a plant mass M_p = ``mass_ratio`` · M, with a hovering leader."""
    alpha = np.asarray(gains.position)
    force = np.asarray(force, dtype=np.float64)
    gravity = np.zeros(3)
    gravity[2] = params.gravity
    unmodelled = (np.asarray(mass_ratio, dtype=np.float64)[..., None] - 1.0) * gravity + force / params.mass
    return (alpha[2] / alpha[0]) * unmodelled
