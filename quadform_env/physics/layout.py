"""Named layout of the 14-state quadrotor, its inputs and its flat outputs.

Every module indexes states through these names; no bare indices elsewhere. Slices serve
numpy code; the integer offsets serve compiled code, which reads module constants as
compile-time constants (component k of a 3-vector block starts at ``offset + k``).

State Π (eq. 4), the paper's frame with the z axis pointing down:

======  ==========================  ========
index   quantity                    unit
======  ==========================  ========
0-2     position p = (x, y, z)      m
3-5     velocity v = ṗ              m/s
6       thrust ζ                    N
7       thrust rate ξ = ζ̇           N/s
8-10    Euler angles (φ, θ, ψ)      rad
11-13   Euler rates (η, β, γ)       rad/s
======  ==========================  ========

Physical input U = (ū1, u2, u3, u4): thrust acceleration ζ̈ [N/s²] and the three torques
[N m]. Virtual input r = (r̄, r4): snap of the position r̄ = p'''' [m/s⁴] and yaw
acceleration r4 = ψ̈ [rad/s²].

Flat vector of one quadrotor (what every law and observation uses), 14 entries:
[p (3), ṗ (3), p̈ (3), p''' (3), ψ, ψ̇]; S^k occupies ``FLAT_POSITION + 3 (k − 1)`` … ``+ 2``.
"""

from __future__ import annotations

STATE_DIM = 14
INPUT_DIM = 4

POSITION = slice(0, 3)
VELOCITY = slice(3, 6)
THRUST = 6
THRUST_RATE = 7
ATTITUDE = slice(8, 11)
ROLL = 8
PITCH = 9
YAW = 10
EULER_RATES = slice(11, 14)
ROLL_RATE = 11
PITCH_RATE = 12
YAW_RATE = 13

#: First entries of the 3-vector blocks of the state.
POSITION_X = 0
VELOCITY_X = 3

# Physical input U.
THRUST_ACCEL = 0
TORQUES = slice(1, 4)

# Virtual input r.
SNAP = slice(0, 3)
YAW_ACCEL = 3

# Flat state: S has shape (..., 4, 3) with rows [p, ṗ, p̈, p'''], s has shape (..., 2) = [ψ, ψ̇].
FLAT_ORDER = 4
YAW_ORDER = 2
FLAT_SIZE = FLAT_ORDER * 3 + YAW_ORDER
FLAT_POSITION = 0
FLAT_VELOCITY = 3
FLAT_ACCELERATION = 6
FLAT_JERK = 9
FLAT_YAW = 12
FLAT_YAW_RATE = 13
