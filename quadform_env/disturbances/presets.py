r"""Named presets of the robust world, each calibrated to a "moderate" severity for the training
task: the reference law's formation RMSE grows clearly (at least 1.5 × nominal on the robust
suite) while it still completes most episodes. ``robust`` draws one of them (or the nominal
world) per episode.

Every preset is a family with a ``severity`` (1 = the preset; 0 = the nominal world for the
plant, the noise and the links, and still air with the rotor drag left on for the wind; larger
is harsher), which ``quadform robustness`` sweeps. The calibration is a property of the
training task (0.05 s control period, six followers on the paper's ring, a hovering leader);
see the user guide's robust-world page (docs/guide/robust-world.md) for the measured table.
"""

from __future__ import annotations

from quadform_env.sim.effects import EpisodeMixture

from ._values import Range
from .forces import Wind
from .links import LinkDelay, PacketLoss, SwitchingTopology
from .plant import ModelMismatch
from .rotors import Rotors
from .sensors import SensorNoise


def wind(severity: float = 1.0) -> tuple:
    """A breeze up to 0.15 s m/s in any horizontal direction, Dryden gusts with W₂₀ = 1.5 s m/s,
    and gust impulses of 0.3 s N (1 % of the steps), through 0.15 N s/m of rotor drag."""
    s = float(severity)
    return (
        Wind(
            mean=Range((-0.15 * s, -0.15 * s, 0.0), (0.15 * s, 0.15 * s, 0.0)),
            wind_at_20ft=1.5 * s,
            drag=0.15,
            impulse_probability=0.01 if s > 0 else 0.0,
            impulse_force=0.3 * s,
        ),
    )


def mismatch(severity: float = 1.0) -> tuple:
    """Mass within ±0.4 s % and inertia within ±20 s % of nominal, per follower and episode."""
    s = float(severity)
    return (ModelMismatch(mass_scale=(1.0 - 0.004 * s, 1.0 + 0.004 * s), inertia_scale=(1.0 - 0.2 * s, 1.0 + 0.2 * s)),)


def rotors(severity: float = 1.0) -> tuple:
    """Rotors with thrust-to-weight 1 + (0.4 … 0.8)/s, motor lag (20 … 40)(1 + s) ms, and each rotor
    delivering (1 − 3·10⁻⁴ s) … 1 of its command: a tiny imbalance, but a torque bias the inner
    loop does not know, which the law amplifies like a snap disturbance (by 1/α¹)."""
    s = max(float(severity), 1e-3)
    return (
        Rotors(
            thrust_to_weight=(1.0 + 0.4 / s, 1.0 + 0.8 / s),
            time_constant=(0.02 * (1.0 + s), 0.04 * (1.0 + s)),
            efficiency=(1.0 - 3e-4 * s, 1.0),
        ),
    )


def noise(severity: float = 1.0) -> tuple:
    """Measurement noise of 1.2 s × (2 cm, 2 cm/s, 5 cm/s², 0.1 m/s³, 0.01 rad, 0.01 rad/s)."""
    s = 1.2 * float(severity)
    return (
        SensorNoise(
            position=0.02 * s, velocity=0.02 * s, acceleration=0.05 * s, jerk=0.1 * s, yaw=0.01 * s, yaw_rate=0.01 * s
        ),
    )


def links(severity: float = 1.0) -> tuple:
    """Links that drop (6 s % per step, back at 2 % per step), data 1 … 6 s steps old and
    45 s % packet loss in bursts of 4 steps (capped at 75 %: bursts of b̄ = 4 steps allow
    at most 80 %, where P(good → bad) = p / (b̄ (1 − p)) reaches 1)."""
    s = float(severity)
    high = max(0, round(6 * s))
    return (
        SwitchingTopology(drop_probability=min(1.0, 0.06 * s), return_probability=0.02),
        LinkDelay(steps=(min(1, high), high)),
        PacketLoss(probability=min(0.75, 0.45 * s), mean_burst=4.0),
    )


def combined(severity: float = 1.0) -> tuple:
    """All five families at once, each at 0.3 of its preset's severity (their effects add up),
    the links delayed and lossy but not switching: with sensor noise, a team that loses the
    leader (Lemma 1 fails while its links are down) drifts away from it as a random walk, which
    dominates every other effect (see docs/guide/robust-world.md)."""
    part = 0.3 * float(severity)
    delay_and_loss = tuple(effect for effect in links(part) if not isinstance(effect, SwitchingTopology))
    return wind(part) + mismatch(part) + rotors(part) + noise(part) + delay_and_loss


PRESETS = {"wind": wind, "mismatch": mismatch, "rotors": rotors, "noise": noise, "links": links, "combined": combined}


def preset(name: str, severity: float = 1.0) -> tuple:
    """The effects of preset ``name`` (one of :data:`PRESETS`, or ``robust``: a mixture of all,
    and the nominal world, drawn per episode) at ``severity``."""
    if name == "robust":
        return (robust(severity),)
    if name not in PRESETS:
        raise ValueError(f"unknown disturbance preset {name!r}; choose one of {sorted(PRESETS) + ['robust']}")
    return PRESETS[name](severity)


def robust(severity: float = 1.0) -> EpisodeMixture:
    """The nominal world or one preset per episode, uniformly."""
    names = ("nominal",) + tuple(PRESETS)
    return EpisodeMixture(options=((),) + tuple(PRESETS[name](severity) for name in PRESETS), names=names)
